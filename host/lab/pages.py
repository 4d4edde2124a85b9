"""``djsm results``: docs/results.md, its figures and the README's learning block.

Every number on the page comes from stored runs (:mod:`host.lab.store`) of the
studies of :mod:`host.lab.studies`: summaries, tables, figures and the text around
them are made here, and nothing is typed by hand.
"""

from __future__ import annotations

import collections
import json
import statistics
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from host.doc_blocks import update_file
from host.errors import UsageError
from host.lab.experiment import RunSpec
from host.lab.presets import canonical
from host.lab.pool import Jobs
from host.lab.store import RunStore
from host.outputs import write_text_whole
from host.lab.studies import CONTROL_TRAIN_S, PAPER_TARGETS, Log, Plan, run_studies
from host.ui.tables import format_run_kb, summary_line

# --- summaries ---------------------------------------------------------------------


def _pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.0f}%" if d else "-"


def study_summary(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(runs)
    good = sum(r["result"] == "good" for r in runs)
    train_s = [r["training"]["sim_seconds"] for r in runs]
    laps = [r["training"]["laps"] for r in runs]
    within = sum(r["training"]["complete"] and r["training"]["laps"] <= 2.0 for r in runs)
    return {
        "runs": n,
        "good": good,
        "good_rate": good / n if n else 0.0,
        "good_v1": sum(r["result_v1"] == "good" for r in runs),
        "rule_share_median": statistics.median(r["evaluation"]["rule_share"] for r in runs) if n else 0.0,
        "lap_time_ratio_median": statistics.median(r["evaluation"]["lap_time_ratio"] for r in runs) if n else 0.0,
        "train_s_median": statistics.median(train_s) if n else 0.0,
        "train_s_p90": sorted(train_s)[int(0.9 * (n - 1))] if n else 0.0,
        "laps_median": statistics.median(laps) if n else 0.0,
        "complete": sum(r["training"]["complete"] for r in runs),
        "within_two_laps": within,
        "within_two_laps_rate": within / n if n else 0.0,
        "pos_median": statistics.median(len(r["positive"]) for r in runs) if n else 0,
        "neg_median": statistics.median(len(r["negative"]) for r in runs) if n else 0,
        "no_negative": sum(not r["negative"] for r in runs),
        "stuck": sum(r["training"].get("stuck_under_rule_s", 0.0) >= STUCK_S for r in runs),
        "home_trap": sum(is_home_trap(r) for r in runs),
    }


#: A run whose robot sat this long under one rule without moving is stuck (failure mode 1).
STUCK_S = 30.0
#: So many homes with no (+)hypothesis at the end is the rule-5 home trap (failure mode 2).
HOME_TRAP_HOMES = 100


def is_home_trap(run: dict[str, Any]) -> bool:
    return run["training"]["homes"] >= HOME_TRAP_HOMES and not run["positive"]


def table(rows: Sequence[tuple[str, ...]], header: tuple[str, ...]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(out)


def summary_rows(groups: dict[tuple[str, ...], list[dict[str, Any]]],
                 controls: dict[tuple[str, ...], list[dict[str, Any]]] | None = None) -> list[tuple[str, ...]]:
    """One row per group; with ``controls`` (the same keys, training cut to nothing) the
    untrained control's good rate stands beside each good rate."""
    rows = []
    for key, runs in groups.items():
        s = study_summary(runs)
        control = "-"
        if controls is not None and controls.get(key):
            c = study_summary(controls[key])
            control = f"{c['good']}/{c['runs']} ({_pct(c['good'], c['runs'])})"
        rows.append((*key, f"{s['good']}/{s['runs']} ({_pct(s['good'], s['runs'])})", control,
                     f"{s['good_v1']}/{s['runs']}", f"{s['rule_share_median']:.3f}",
                     f"{s['lap_time_ratio_median']:.2f}",
                     f"{s['train_s_median']:.0f} / {s['train_s_p90']:.0f}", f"{s['laps_median']:.2f}",
                     f"{s['within_two_laps']}/{s['runs']}", f"{s['pos_median']:g} / {s['neg_median']:g}",
                     f"{s['stuck']} / {s['home_trap']}"))
    return rows


def teacher_rows(groups: dict[tuple[str, ...], list[dict[str, Any]]]) -> list[tuple[str, ...]]:
    rows = []
    for key, runs in groups.items():
        probed = [r["teacher_match"] for r in runs if "teacher_match" in r]
        if not probed:
            continue

        def median(values: Iterable[float]) -> str:
            return f"{statistics.median(values):g}"

        rows.append((*key, median(r["training"]["examples_pos"] for r in runs),
                     median(len(r["positive"]) for r in runs), median(m["by_rule"] for m in probed),
                     median(m.get("met", 0) for m in probed), median(m.get("same_met", 0) for m in probed),
                     f"{sum(m.get('same_met', -1) == m.get('met') for m in probed)}/{len(probed)}"))
    return rows


SUMMARY_HEADER = ("good", "untrained control", "good, earlier definition", "rule share (median)",
                  "2-lap time / teacher's (median)", "training s (median / p90)", "training laps (median)",
                  "complete within 2 laps", "(+)/(−) hypotheses (median)", "stuck / home trap")


def group(runs: Iterable[dict[str, Any]], *keys: str) -> dict[tuple[str, ...], list[dict[str, Any]]]:
    out: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for r in runs:
        out.setdefault(tuple(str(r[k]) for k in keys), []).append(r)
    return out


def idea_effects(abl: dict[tuple[str, ...], list[dict[str, Any]]]) -> list[str]:
    """One line per variant: its good rate against paper's, per target, in points."""
    rate = {k: study_summary(v)["good_rate"] * 100 for k, v in abl.items()}
    lines = ["Against `paper` on the same seeds (good rate, percentage points):", ""]
    for variant in dict.fromkeys(k[0] for k in abl):
        if variant == "paper":
            continue
        parts = []
        for (v, target), r in rate.items():
            base = rate.get(("paper", target))
            if v == variant and base is not None:
                parts.append(f"`{target}` {r:.0f}% ({r - base:+.0f})")
        lines.append(f"* `{variant}`: " + ", ".join(parts))
    return lines


def example_tables(runs: Sequence[dict[str, Any]], count: int = 3) -> str:
    """The first ``count`` runs' knowledge bases as the paper prints them."""
    parts = []
    for r in runs[:count]:
        kb = format_run_kb(r)
        parts.append(f"seed {r['seed']}, track {r['track']}:\n\n```\n{kb}\n```")
    return "\n\n".join(parts)


# --- figures -------------------------------------------------------------------------


def figure_good_rates(groups: dict[tuple[str, ...], list[dict[str, Any]]], path: Path, title: str,
                      controls: dict[tuple[str, ...], list[dict[str, Any]]] | None = None) -> None:
    """Good rate per group, each beside its untrained control and its earlier verdict."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [" / ".join(k) for k in groups]
    rates = [study_summary(v)["good_rate"] * 100 for v in groups.values()]
    earlier = [100 * study_summary(v)["good_v1"] / max(1, len(v)) for v in groups.values()]
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(labels) + 1.6))
    y = list(range(len(labels)))
    ax.barh([k - 0.27 for k in y], rates, height=0.27, color="#3b7dd8", label="good (DESIGN section 5)")
    if controls is not None:
        ctl = [study_summary(controls.get(k, []))["good_rate"] * 100 for k in groups]
        ax.barh(y, ctl, height=0.27, color="#888888", label="untrained control (must be 0)")
    ax.barh([k + 0.27 for k in y], earlier, height=0.27, color="#e0a030", label="good, earlier definition")
    ax.set_yticks(y, labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.axvline(95, color="#c33", lw=1, ls="--")
    ax.set_xlabel("runs, %")
    ax.set_title(title)
    ax.legend(fontsize="x-small", loc="lower right", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_training(groups: dict[tuple[str, ...], list[dict[str, Any]]], path: Path, cap_s: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for key, runs in groups.items():
        label = " / ".join(key)
        axes[0].hist([r["training"]["sim_seconds"] for r in runs], bins=30, range=(0, cap_s), histtype="step",
                     label=label)
        axes[1].hist([r["training"]["laps"] for r in runs], bins=30, range=(0, 6), histtype="step", label=label)
    axes[0].set_xlabel("training, simulated s")
    axes[1].set_xlabel("training, laps")
    for ax in axes:
        ax.set_ylabel("runs")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- the page ------------------------------------------------------------------------


def readme_learning(plan: Plan, runs: dict[str, list[dict[str, Any]]]) -> str:
    """The README's learning block: good runs of ``paper``, the recommended preset and
    the reflex presets per target and track, each beside its untrained control, and the
    paper's observations in numbers."""
    tracks = [RunSpec(track=tr).load_track().name for tr in plan.tracks]
    columns = [("reproduction", "paper"), ("recommended", canonical(plan.recommended)),
               *(("earlier", canonical(v)) for v in plan.earlier), *(("reflex", canonical(v)) for v in plan.reflexes)]

    def cell(study: str, variant: str, target: str, track: str) -> str:
        sel = [r for r in runs[study] if (r["variant"], r["target"], r["track"]) == (variant, target, track)]
        ctl = [r for r in runs[f"{study} control"]
               if (r["variant"], r["target"], r["track"]) == (variant, target, track)]
        s, c = study_summary(sel), study_summary(ctl)
        return f"{s['good']}/{s['runs']} (control {c['good']}/{c['runs']}; earlier {s['good_v1']})"

    rows = [(t, tr, *(cell(st, v, t, tr) for st, v in columns)) for t in PAPER_TARGETS for tr in tracks]
    repro = runs["reproduction"]
    good_paper = [r for r in repro if r["result"] == "good"]
    gen = [study_summary(v) for (t, tr), v in group(runs["generalisation"], "target", "track").items()
           if not (t in PAPER_TARGETS and tr in tracks)]
    rec = study_summary(runs["recommended"])
    lines = [
        f"From `djsm results {plan.options()} --readme README.md` (the whole page, its "
        "figures and every run are in [docs/results.md](docs/results.md)). Good runs under DESIGN section 5 per "
        "target and track; beside each, the same runs untrained (training cut to "
        f"{CONTROL_TRAIN_S} s: nothing learned) and the count under the earlier definition (`result_v1`):",
        "",
        table(rows, ("target", "track", *(f"`{v}`" + (" (default)" if st == "recommended" else "")
                                        for st, v in columns))),
        "",
        f"* `{canonical(plan.recommended)}` (default): median rule share {rec['rule_share_median']:.3f}, median "
        f"two-lap time {rec['lap_time_ratio_median']:.2f} × the teacher's, training complete within two laps "
        f"in {rec['within_two_laps']} of {rec['runs']} runs.",
        *(f"* `{v}` (the default before): median rule share {e['rule_share_median']:.3f}, median two-lap time "
          f"{e['lap_time_ratio_median']:.2f} × the teacher's, good in {e['good']} of {e['runs']} runs against "
          f"{rec['good']} of {rec['runs']}."
          for v in map(canonical, plan.earlier)
          for e in [study_summary([r for r in runs["earlier"] if r["variant"] == v])] if e["runs"]),
        f"* `paper`: the robot sat under one rule without moving for {STUCK_S:.0f} s or more in "
        f"{sum(r['training'].get('stuck_under_rule_s', 0) >= STUCK_S for r in repro)} of {len(repro)} runs, "
        f"and was caught in the rule-5 home trap ({HOME_TRAP_HOMES}+ homes, no (+)hypothesis) in "
        f"{sum(is_home_trap(r) for r in repro)}.",
    ]
    if good_paper:
        lines.append(f"* `paper`'s good runs ({len(good_paper)}) trained a median "
                     f"{statistics.median(r['training']['sim_seconds'] for r in good_paper):.0f} s and "
                     f"{statistics.median(r['training']['laps'] for r in good_paper):.2f} laps; all its runs "
                     f"{statistics.median(r['training']['sim_seconds'] for r in repro):.0f} s and "
                     f"{statistics.median(r['training']['laps'] for r in repro):.2f} laps.")
    if gen:
        rates = [g["good_rate"] * 100 for g in gen]
        spread = f"{min(rates):.0f}%" if min(rates) == max(rates) else f"{min(rates):.0f}% to {max(rates):.0f}%"
        lines.append(f"* On the tracks and targets the project was never tuned on, "
                     f"`{canonical(plan.recommended)}` is good in {spread} of runs ({len(gen)} target and track "
                     f"pairs, {sum(g['runs'] for g in gen)} runs).")
    goals = learning_goals(plan, runs)
    if goals:
        lines += ["", f"The learning goals, for `{canonical(plan.recommended)}` (default); where a goal is for each "
                  "cell, the worst cell is measured:", "",
                  table([(g, b, m, "yes" if ok else "**no**") for g, b, m, ok in goals],
                        ("goal", "bound", "measured", "met"))]
    return "\n".join(lines)


#: The learning goals the README's block holds the default to (what "learned" must show).
GOOD_AT_LEAST = 0.95
RULE_SHARE_AT_LEAST = 0.98
LAP_RATIO_AT_MOST = 1.3
COMPLETE_AT_LEAST = 0.90
NEW_GOOD_AT_LEAST = 0.90
TEACHER_LAP_RATIO_AT_MOST = 1.1


def learning_goals(plan: Plan, runs: dict[str, list[dict[str, Any]]]) -> list[tuple[str, str, str, bool]]:
    """(goal, bound, measured, met) for the recommended preset: each built-in cell must
    meet a per-cell goal, so the worst cell is what is measured, named beside it."""
    rec = canonical(plan.recommended)
    tracks = {RunSpec(track=tr).load_track().name for tr in plan.tracks}

    def cells(study: str, keep: Callable[[str, str], bool] = lambda t, tr: True
              ) -> dict[tuple[str, ...], dict[str, Any]]:
        mine = [r for r in runs.get(study, []) if r["variant"] == rec]
        return {k: study_summary(v) for k, v in group(mine, "target", "track").items() if keep(*k)}

    goals: list[tuple[str, str, str, bool]] = []

    def per_cell(goal: str, summaries: dict[tuple[str, ...], dict[str, Any]], key: str, bound: float,
                 at_most: bool, fmt: str, extra: str = "") -> None:
        """A goal each cell must meet, measured on its worst cell, which is named."""
        (t, tr), s = (max if at_most else min)(summaries.items(), key=lambda kv: kv[1][key])
        value = s[key]
        shown = fmt.format(bound) if "%" in fmt else f"{bound:g}"
        said = f"at most {shown}" if at_most else f"at least {shown}"
        goals.append((goal, said, f"{fmt.format(value)} ({t}, {tr}){extra}",
                      value <= bound if at_most else value >= bound))

    control = [r for r in runs.get("recommended control", []) if r["variant"] == rec]
    bad_control = sum(r["result"] == "good" for r in control)
    goals.append((f"untrained control (training cut to {CONTROL_TRAIN_S} s) good", "0 runs",
                  f"{bad_control} of {len(control)}", bad_control == 0))
    main = cells("recommended")
    if main:
        per_cell("good, each built-in track and target", main, "good_rate", GOOD_AT_LEAST, False, "{:.0%}")
        per_cell("median rule share, each of them", main, "rule_share_median", RULE_SHARE_AT_LEAST, False,
                 "{:.3f}")
        per_cell("median two-lap time / teacher's, each of them", main, "lap_time_ratio_median",
                 LAP_RATIO_AT_MOST, True, "{:.2f}")
        done = sum(s["within_two_laps"] for s in main.values())
        total = sum(s["runs"] for s in main.values())
        # One decimal: a whole percent would show 538 of 600 as the 90% it misses.
        goals.append(("training complete within two laps, of all those runs", f"at least {COMPLETE_AT_LEAST:.0%}",
                      f"{done} of {total} ({done / total:.1%})", done >= COMPLETE_AT_LEAST * total))
        # The goal can be read per cell too, as its other goals are: both are shown.
        per_cell("training complete within two laps, each of them", main, "within_two_laps_rate",
                 COMPLETE_AT_LEAST, False, "{:.1%}")
    new = cells("generalisation", lambda t, tr: not (t in PAPER_TARGETS and tr in tracks))
    if new:
        good = sum(s["good"] for s in new.values())
        total = sum(s["runs"] for s in new.values())
        per_cell("good, each track and target never tuned on", new, "good_rate", NEW_GOOD_AT_LEAST, False,
                 "{:.0%}", f"; {good} of {total} in all")
    taught = cells("teacher")
    if taught:
        per_cell("teacher mode: good, each built-in track", taught, "good_rate", GOOD_AT_LEAST, False, "{:.0%}")
        per_cell("teacher mode: median two-lap time / teacher's", taught, "lap_time_ratio_median",
                 TEACHER_LAP_RATIO_AT_MOST, True, "{:.2f}")
        probed = [r["teacher_match"] for r in runs["teacher"] if r["variant"] == rec and "teacher_match" in r]
        same = sum(m.get("same_met", -1) == m.get("met") for m in probed)
        goals.append(("teacher mode: moves as the teacher in every state it met", "every run",
                      f"{same} of {len(probed)} runs", bool(probed) and same == len(probed)))
    return goals


#: The run the README shows as what ``djsm run --seed N`` prints (the default target and track).
EXAMPLE_SEED = 3


def readme_example(runs: dict[str, list[dict[str, Any]]]) -> str | None:
    """The README's example block: the recommended variant's run of seed EXAMPLE_SEED,
    P2 on the oval (what ``djsm run --seed EXAMPLE_SEED`` prints, but its wall time);
    None when the plan has no such run."""
    spec = RunSpec(seed=EXAMPLE_SEED)
    run = next((r for r in runs["recommended"]
                if (r["target"], r["track"], r["seed"]) == (spec.target, spec.track, spec.seed)), None)
    if run is None:
        return None
    table = format_run_kb(run)
    return "\n".join([f"`djsm run --seed {EXAMPLE_SEED}` prints (the run is in docs/results/runs.jsonl; "
                      "the wall time it adds is left out):", "", "```", table, summary_line(run), "```"])


def regenerate(out: Path, plan: Plan, jobs: Jobs, log: Log, machine: dict[str, Any], run: bool = True,
               readme: Path | None = None) -> Path:
    """Run what the store lacks (unless ``run`` is off), then write ``out/results.md``
    and its figures from the stored runs, and the learning block of ``readme``."""
    fig_dir = out / "results"
    store = RunStore(fig_dir / "runs.jsonl")
    studies = plan.studies()
    if not run:
        # A page of whole tables, or none: a study with no stored run has nothing to show.
        empty = [name for name, study in studies.items() if len(store.missing(study.specs())) == len(study.specs())]
        if empty:
            raise UsageError(f"--no-run: {fig_dir / 'runs.jsonl'} holds no run of {', '.join(empty)}; run without "
                             "--no-run to make them, or give the seed counts the stored runs were made with")
    out.mkdir(parents=True, exist_ok=True)
    fig_dir.mkdir(exist_ok=True)
    runs = dict(zip(studies, run_studies(list(studies.values()), store, jobs, log, run)))
    if run:
        store.compact()  # what a changed judgement left behind goes; `--no-run` writes no run
    baseline_text = _baseline_section(plan, jobs, log, fig_dir, run)
    page = _page(plan, runs, fig_dir, baseline_text, machine)
    path = out / "results.md"
    path.write_text(page)
    if readme is not None:
        update_file(readme, "learning", readme_learning(plan, runs))
        example = readme_example(runs)
        if example is not None:
            update_file(readme, "example", example)
    return path


def _baseline_key(method: str, target: str, track: str, seed: int, budget_s: float,
                  variant: str) -> tuple[str, str, str, int, float, str]:
    """What decides a baseline run: the DJSM variant too, which Q-learning has none of."""
    return (method, target, track, seed, float(budget_s), canonical(variant) if method == "djsm" else "")


def _baseline_current(row: dict[str, Any]) -> bool:
    """A cached DJSM row judged as runs are now (each start on a robot of its own) and
    named by what it ran (a canonical spelling: ``default`` moves)."""
    return row["method"] != "djsm" or ("start_seeds" in row["evaluation"] and canonical(row["variant"]) == row["variant"])


def _baseline_section(plan: Plan, jobs: Jobs, log: Log, fig_dir: Path, run: bool = True) -> str:
    from host.lab import baseline

    parts = []
    cache = fig_dir / "baseline.jsonl"
    done = {}
    if cache.exists():
        lines = cache.read_text().splitlines()
        kept = [line for line in lines if _baseline_current(json.loads(line))]
        if run and len(kept) < len(lines):
            write_text_whole(cache, "".join(line + "\n" for line in kept))  # to be made again
        for line in kept:
            row = json.loads(line)
            done[_baseline_key(row["method"], row["target"], row["track"], row["seed"], row["budget_s"],
                               row.get("variant", ""))] = row
    wanted = {target: baseline.make_tasks(target, plan.tracks[0], range(1, plan.baseline_seeds + 1), plan.budgets,
                                          plan.recommended) for target in PAPER_TARGETS}
    keys = {t: _baseline_key(t.method, t.target, t.track, t.seed, t.budget_s, t.variant)
            for tasks in wanted.values() for t in tasks}
    todo = []
    for target, tasks in wanted.items():
        missing = [t for t in tasks if keys[t] not in done]
        if missing and not run:
            log(f"baseline {target}: {len(missing)} runs missing")
            wanted[target] = [t for t in tasks if t not in missing]
        elif missing:
            log(f"baseline {target}: {len(missing)} runs to do")
            todo += missing
    # Both targets' runs in one map: each target's few alone would leave cores idle.
    for task, row in zip(todo, baseline.map_tasks(todo, jobs) if todo else []):
        done[keys[task]] = row
        with cache.open("a") as f:
            f.write(json.dumps(row) + "\n")
    for target, tasks in wanted.items():
        rows = [done[keys[t]] for t in tasks]
        title = f"target {target}, track {plan.tracks[0]}, DJSM variant {canonical(plan.recommended)}"
        parts.append("```\n" + baseline.format_table(baseline.budget_summary(rows), title) + "\n```")
    return "\n\n".join(parts)


def cost_line(runs: dict[str, list[dict[str, Any]]], machine: dict[str, Any]) -> str:
    """What the page's runs cost: the sum of their wall times (``timing.wall_s``), and
    what that makes a regeneration from nothing with one job per core."""
    unique = {id(r): r for study in runs.values() for r in study}.values()
    seconds = sum(r.get("timing", {}).get("wall_s", 0.0) for r in unique)
    cores = max(1, int(machine.get("cores") or 1))
    # The firmware changes how long a run takes, never what it gives (the differential tests).
    ran = collections.Counter("the C firmware compiled for this machine" if r.get("timing", {}).get("where") == "native"
                              else "the firmware model" for r in unique)
    on = ", ".join(f"{n} on {firmware}" for firmware, n in sorted(ran.items()))
    return (f"Its {len(unique)} DJSM runs ({on}) took {seconds / 60:.0f} min of one core in all (the sum of their "
            f"`timing.wall_s`), about {seconds / 60 / cores:.0f} min of wall time with `--jobs {cores}` "
            "(the Q-learning baseline comes on top).")


def _page(plan: Plan, runs: dict[str, list[dict[str, Any]]], fig_dir: Path, baseline_text: str,
          machine: dict[str, Any]) -> str:
    rel = fig_dir.name
    head = ("variant", "target", "track")

    def grouped(study: str, *keys: str) -> tuple[dict[tuple[str, ...], list[dict[str, Any]]],
                                                 dict[tuple[str, ...], list[dict[str, Any]]]]:
        return group(runs[study], *keys), group(runs.get(f"{study} control", []), *keys)

    repro, repro_c = grouped("reproduction", *head)
    rec, rec_c = grouped("recommended", *head)
    reflex, reflex_c = grouped("reflex", *head)
    earlier, earlier_c = grouped("earlier", *head)
    abl, abl_c = grouped("ablation", "variant", "target")
    gen, gen_c = grouped("generalisation", *head)
    teacher, teacher_c = grouped("teacher", *head)
    figure_good_rates({**repro, **rec, **earlier, **reflex}, fig_dir / "good_rate.png", "good runs (DESIGN section 5)",
                      {**repro_c, **rec_c, **earlier_c, **reflex_c})
    figure_training(group(runs["reproduction"] + runs["recommended"], "variant", "target"), fig_dir / "training.png",
                    plan.max_train_s)
    if abl:
        figure_good_rates(abl, fig_dir / "ablation.png", f"one idea at a time ({plan.tracks[0]}, "
                                                         f"{plan.ablation_seeds} seeds)", abl_c)
    lines = [
        "# Results",
        "",
        "Regenerated by `djsm results` (every figure and table on this page is its output;",
        f"each run is one line of `{rel}/runs.jsonl`). Machine: {machine.get('cores')} cores, "
        f"{machine.get('cpu')}, Python {machine.get('python')}. {cost_line(runs, machine)}",
        "",
        "A run trains from the track's home pose until a whole lap passes without an unknown state, or two laps",
        f"of progress, or {plan.max_train_s:g} s of simulated time, whichever comes first (the same budget for every "
        "variant;",
        "laps count progress along the centreline made within three line widths of it).",
        "Then it is judged by DESIGN section 5, which judges the knowledge base: learning frozen, four starts",
        "on the line; each must make two laps of progress along the line within two times the built-in",
        "teacher's time, never stay more than 3 line widths off it for over 2 s, and take at least 95% of its",
        "ticks' actions from what was learned (a random draw, a reflex or a scripted move counts against it).",
        "",
        f"Every good rate stands beside its **untrained control**: the same runs with training cut to "
        f"{CONTROL_TRAIN_S} s, nothing learned. A rate the control reaches too shows nothing. The column",
        "*good, earlier definition* is `result_v1` (three times the teacher's time, progress counted anywhere,",
        "no rule share), under which the untrained reflex presets were good. *Stuck / home trap* counts the",
        f"paper's two failure modes: a robot that sat under one rule without moving for {STUCK_S:.0f} s or more",
        f"(no timeout applies to a rule's action), and one sent home {HOME_TRAP_HOMES} or more times that ends",
        "with no (+)hypothesis (rule 5 judges every way from home bad).",
        "",
        f"Seeds: {plan.seeds} per target and track in sections 1 and 2, {plan.ablation_seeds} per variant and",
        f"target for the reflex presets and the ablation, {plan.generalisation_seed_count()} per target and track for",
        f"the generalisation check, {plan.baseline_seeds} per budget in section 3, {plan.teacher_seeds} per track",
        f"in section 4 (`djsm results {plan.options()}`).",
        "",
        "## 1. The paper's method, reproduced (variant `paper`)",
        "",
        table(summary_rows(repro, repro_c), head + SUMMARY_HEADER),
        "",
        f"![good rate]({rel}/good_rate.png)",
        "",
        f"![training time]({rel}/training.png)",
        "",
    ]
    lines += _failure_traces(runs["reproduction"])
    for target in PAPER_TARGETS:
        sel = [r for r in runs["reproduction"] if r["target"] == target]
        lines += [f"Example knowledge bases, target `{target}` (the first three runs):", "",
                  example_tables(sel), ""]
    lines += [
        f"## 2. Beating the paper: `{canonical(plan.recommended)}` (`default`)",
        "",
        table(summary_rows(rec, rec_c), head + SUMMARY_HEADER),
        "",
    ]
    for target in PAPER_TARGETS:
        sel = [r for r in runs["recommended"] if r["target"] == target]
        lines += [f"Example knowledge bases, target `{target}`:", "", example_tables(sel), ""]
    if earlier:
        lines += ["### The default before, for comparison", "",
                  "The same seeds, targets and tracks as the default (docs/djsm.md says why the default moved).", "",
                  table(summary_rows(earlier, earlier_c), head + SUMMARY_HEADER), ""]
    lines += [
        "### The presets that drive by a reflex, for comparison",
        "",
        "They turn to where the line was last seen by a hand-written reflex (`recover`) and drive from home to",
        "the line by a script (`approach`); the reflex's ticks count against the rule share.",
        "",
        table(summary_rows(reflex, reflex_c), head + SUMMARY_HEADER),
        "",
    ]
    if abl:
        lines += [f"### One idea at a time, from `paper` and from `{canonical(plan.recommended)}` "
                  f"(track {plan.tracks[0]})", "",
                  table(summary_rows(abl, abl_c), ("variant", "target") + SUMMARY_HEADER), "",
                  f"![ablation]({rel}/ablation.png)", "", *idea_effects(abl), ""]
    lines += [
        "### On tracks and targets the project was never tuned on",
        "",
        table(summary_rows(gen, gen_c), head + SUMMARY_HEADER),
        "",
        "## 3. Against tabular Q-learning at equal budgets of simulated training time",
        "",
        baseline_text,
        "",
        "## 4. Learning from the teacher (teacher mode)",
        "",
        "The teacher reads the sensors with the firmware's thresholds and hysteresis, so its examples never",
        "contradict. A single example is no JSM hypothesis: `paper` knows no rule for a state the teacher met",
        "once with its own move, and on the oval and the S-bend the teacher meets three states, each with",
        "another move. `exact` lets the (+)example of exactly the state decide first.",
        "",
        table(summary_rows(teacher, teacher_c), head + SUMMARY_HEADER),
        "",
    ]
    lines += ["Whether the robot moves as the teacher: its move in each of the 16 line states, asked in work "
              "mode after training (the lost state last, after the line has been seen, as the teacher meets "
              "it), against the teacher's (medians over the seeds):", "",
              table(teacher_rows(teacher),
                    head + ("(+)examples", "(+)hypotheses", "states a rule decides", "states the teacher met",
                            "of those, moved as the teacher", "runs moving as the teacher in every state it met")),
              ""]
    lines += ["Example knowledge bases learned from the teacher:", "", example_tables(runs["teacher"], 2), ""]
    return "\n".join(lines)


def _failure_traces(runs: Sequence[dict[str, Any]]) -> list[str]:
    """One example of each of the paper's failure modes, from the stored runs."""
    out = ["### The paper's two failure modes", ""]
    stuck = sorted((r for r in runs if r["training"].get("stuck_under_rule_s", 0) >= STUCK_S),
                   key=lambda r: -r["training"]["stuck_under_rule_s"])
    trap = [r for r in runs if is_home_trap(r)]
    if stuck:
        r = stuck[0]
        out += [f"*Stuck under a rule.* Target `{r['target']}`, {r['track']}, seed {r['seed']}: the robot sat "
                f"{r['training']['stuck_under_rule_s']:.0f} s under one rule without moving 2 cm, in "
                f"{r['training']['sim_seconds']:.0f} s of training ({r['training']['homes']} homes). Its rules:", "",
                "```", format_run_kb(r), "```", ""]
    if trap:
        r = max(trap, key=lambda r: r["training"]["homes"])
        out += [f"*The home trap.* Target `{r['target']}`, {r['track']}, seed {r['seed']}: "
                f"{r['training']['homes']} homes in {r['training']['sim_seconds']:.0f} s and no (+)hypothesis; "
                f"rules 1 and 5 judged every move tried on the way from home bad "
                f"({r['training']['classified']} by rule). Its rules:", "", "```", format_run_kb(r), "```", ""]
    if not stuck and not trap:
        out += ["Neither failure mode occurred in these runs.", ""]
    return out
