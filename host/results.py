"""``djsm results``: regenerate docs/results.md and its figures from sweeps.

Every number in docs/results.md comes from runs this module makes: each run is a
pure function of its :class:`~host.experiment.RunSpec`, kept as one JSON line in
``runs.jsonl`` next to the page, so an interrupted regeneration resumes where it
stopped and a reader can load every run.  The plan (what is swept) is the list of
``Study`` objects below.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from sim import BUILTIN_TRACKS

from .doc_blocks import update_file
from .experiment import DEFAULT_VARIANT, RunSpec
from .kb_table import format_run_kb, summary_line
from .presets import canonical, parse_variant
from .sweep import map_runs

PAPER_TARGETS = ("P2", "P1 OR P2 OR P3 OR P4")
#: Targets the project was never tuned on (the generalisation check).
NEW_TARGETS = ("P3", "P2 OR P3", "P1 OR P2")
#: Track files the project was never tuned on, shipped with the results.
NEW_TRACKS = ("docs/results/tracks/hairpin.json", "docs/results/tracks/kidney.json")

#: The lost state as a reflex, with the ideas it combines with (both tables show them).
RECOVER_IDEAS = ("forward_closed_ban_goal_approach_recover", "forward_closed_strict_ban_goal_approach_recover",
                 "forward_closed_ban_goal_approach_analogy_recover",
                 "forward_closed_strict_ban_goal_approach_analogy_recover",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_eager",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_cases",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_untried",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_cases_untried",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_cases_untried_negcases",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_cases_untried_wide",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_cases_untried_wide_crossing",
                 "forward_closed_strict_ban_goal_approach_analogy_recover_cases_untried_wide_crossing_hold")

#: Each idea alone and the combinations worth showing (docs/djsm.md, Variants).
ABLATION = ("paper", "forward", "ban", "closed", "goal", "strict", "forward_ban", "forward_closed_ban",
            "forward_closed_ban_goal", "forward_strict_ban_goal", "retreat", "retreat_closed_ban_goal",
            "forward_closed_ban_goal_patient", "forward_closed_ban_goal_analogy",
            "forward_closed_ban_goal_analogy_always", "forward_closed_ban_goal_approach_analogy",
            "forward_closed_strict_ban_goal_analogy", *RECOVER_IDEAS)

#: Ideas for the lost state, measured where it matters: after the 90° corners.
LOST_IDEAS = ("forward_closed_ban_goal", "forward_closed_strict_ban_goal_analogy", "retreat_closed_ban_goal",
              "retreat_closed_ban_goal_approach", "retreat_closed_strict_ban_goal_approach",
              "retreat_closed_ban_goal_approach_analogy", "retreat_closed_ban_goal_patient_approach_analogy",
              *RECOVER_IDEAS)

Log = Callable[[str], None]


@dataclasses.dataclass(frozen=True)
class Study:
    """One table of the results: runs of some variants over targets, tracks and seeds."""

    name: str
    variants: tuple[str, ...]
    targets: tuple[str, ...]
    tracks: tuple[str, ...]
    seeds: int
    mode: str = "rl"

    def specs(self) -> list[RunSpec]:
        return [
            RunSpec(target=t, seed=s, track=tr, variant=v, mode=self.mode)
            for v in self.variants for t in self.targets for tr in self.tracks
            for s in range(1, self.seeds + 1)
        ]


def spec_key(spec: RunSpec) -> str:
    """A run's key in the store: its spec with the variant as its feature set, so that
    a preset renamed or a variant spelled another way finds the same stored run."""
    fields = dataclasses.asdict(spec)
    fields["variant"] = spec.variant_set().names
    return json.dumps(fields, sort_keys=True)


def _canonical_result(result: dict[str, Any]) -> dict[str, Any]:
    """A stored result as a run made today reports it: the variant in its canonical
    spelling and its ``features`` (runs stored before presets had neither)."""
    variant = parse_variant(result["variant"])
    result["variant"], result["features"] = variant.canonical, variant.names
    return result


class RunStore:
    """runs.jsonl: one line per run, ``{"spec": ..., "result": ...}``."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.runs: dict[str, dict[str, Any]] = {}
        if path.exists():
            for line in path.read_text().splitlines():
                if line.strip():
                    row = json.loads(line)
                    self.runs[spec_key(RunSpec(**row["spec"]))] = _canonical_result(row["result"])

    def missing(self, specs: Iterable[RunSpec]) -> list[RunSpec]:
        return [s for s in specs if spec_key(s) not in self.runs]

    def add(self, spec: RunSpec, result: dict[str, Any]) -> None:
        self.runs[spec_key(spec)] = result
        with self.path.open("a") as f:
            f.write(json.dumps({"spec": dataclasses.asdict(spec), "result": result}) + "\n")

    def get(self, specs: Iterable[RunSpec]) -> list[dict[str, Any]]:
        return [self.runs[spec_key(s)] for s in specs if spec_key(s) in self.runs]


def _identity(variant: str, target: str, seed: int, mode: str, track_name: str) -> tuple[str, str, int, str, str]:
    return (canonical(variant), target, seed, mode, track_name)


def run_study(study: Study, store: RunStore, jobs: int, log: Log, run: bool = True) -> list[dict[str, Any]]:
    """The runs of ``study``, making those the store does not hold yet (unless ``run`` is off)."""
    specs = study.specs()
    todo = store.missing(specs)
    if todo and not run:
        log(f"{study.name}: {len(todo)} of {len(specs)} runs missing; the page shows the others")
    elif todo:
        log(f"{study.name}: {len(todo)} of {len(specs)} runs to do")
        names = {tr: RunSpec(track=tr).load_track().name for tr in study.tracks}
        by_identity = {_identity(s.variant, s.target, s.seed, s.mode, names[s.track]): s for s in todo}
        done = [0]

        def save(result: dict[str, Any]) -> None:
            key = _identity(result["variant"], result["target"], result["seed"], result["mode"], result["track"])
            store.add(by_identity[key], result)
            done[0] += 1
            if done[0] % 25 == 0 or done[0] == len(todo):
                log(f"  {study.name}: {done[0]}/{len(todo)}")

        map_runs(todo, jobs, save)
    return store.get(specs)


# --- summaries ---------------------------------------------------------------------


def _pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.0f}%" if d else "-"


def summarise(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(runs)
    good = sum(r["result"] == "good" for r in runs)
    train_s = [r["training"]["sim_seconds"] for r in runs]
    laps = [r["training"]["laps"] for r in runs]
    return {
        "runs": n,
        "good": good,
        "good_rate": good / n if n else 0.0,
        "train_s_median": statistics.median(train_s) if n else 0.0,
        "train_s_p90": sorted(train_s)[int(0.9 * (n - 1))] if n else 0.0,
        "laps_median": statistics.median(laps) if n else 0.0,
        "complete": sum(r["training"]["complete"] for r in runs),
        "within_two_laps": sum(r["training"]["complete"] and r["training"]["laps"] <= 2.0 for r in runs),
        "pos_median": statistics.median(len(r["positive"]) for r in runs) if n else 0,
        "neg_median": statistics.median(len(r["negative"]) for r in runs) if n else 0,
        "no_negative": sum(not r["negative"] for r in runs),
    }


def table(rows: Sequence[tuple[str, ...]], header: tuple[str, ...]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(out)


def summary_rows(groups: dict[tuple[str, ...], list[dict[str, Any]]]) -> list[tuple[str, ...]]:
    rows = []
    for key, runs in groups.items():
        s = summarise(runs)
        rows.append((*key, f"{s['good']}/{s['runs']} ({_pct(s['good'], s['runs'])})",
                     f"{s['train_s_median']:.0f} / {s['train_s_p90']:.0f}", f"{s['laps_median']:.2f}",
                     f"{s['within_two_laps']}/{s['runs']}", f"{s['pos_median']:g} / {s['neg_median']:g}",
                     f"{s['no_negative']}/{s['runs']}"))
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
                     median(m["same"] for m in probed),
                     f"{sum(m['same'] == m['states'] for m in probed)}/{len(probed)}"))
    return rows


SUMMARY_HEADER = ("good", "training s (median / p90)", "training laps (median)",
                  "complete within 2 laps", "(+)/(−) hypotheses (median)", "runs without (−)")


def group(runs: Iterable[dict[str, Any]], *keys: str) -> dict[tuple[str, ...], list[dict[str, Any]]]:
    out: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for r in runs:
        out.setdefault(tuple(str(r[k]) for k in keys), []).append(r)
    return out


def idea_effects(abl: dict[tuple[str, ...], list[dict[str, Any]]]) -> list[str]:
    """One line per variant: its good rate against paper's, per target, in points."""
    rate = {k: summarise(v)["good_rate"] * 100 for k, v in abl.items()}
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


def figure_good_rates(groups: dict[tuple[str, ...], list[dict[str, Any]]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [" / ".join(k) for k in groups]
    rates = [summarise(v)["good_rate"] * 100 for v in groups.values()]
    fig, ax = plt.subplots(figsize=(8, 0.35 * len(labels) + 1.2))
    ax.barh(range(len(labels)), rates, color="#3b7dd8")
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.axvline(95, color="#c33", lw=1, ls="--")
    ax.set_xlabel("good runs, %")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_training(groups: dict[tuple[str, ...], list[dict[str, Any]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for key, runs in groups.items():
        label = " / ".join(key)
        axes[0].hist([r["training"]["sim_seconds"] for r in runs], bins=30, range=(0, 300), histtype="step", label=label)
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


@dataclasses.dataclass(frozen=True)
class Plan:
    """How many seeds each part of the page gets (the command's options)."""

    seeds: int = 100
    ablation_seeds: int = 30
    baseline_seeds: int = 10
    teacher_seeds: int = 10
    recommended: str = DEFAULT_VARIANT
    ablation: tuple[str, ...] = ABLATION
    lost_ideas: tuple[str, ...] = LOST_IDEAS
    lost_track: str = "corners"
    tracks: tuple[str, ...] = tuple(BUILTIN_TRACKS)
    new_tracks: tuple[str, ...] = NEW_TRACKS
    new_targets: tuple[str, ...] = NEW_TARGETS
    budgets: tuple[float, ...] = (15.0, 30.0, 60.0, 120.0, 300.0)

    def studies(self) -> dict[str, Study]:
        first = self.tracks[:1]
        return {
            "reproduction": Study("reproduction", ("paper",), PAPER_TARGETS, self.tracks, self.seeds),
            "recommended": Study("recommended", (self.recommended,), PAPER_TARGETS, self.tracks, self.seeds),
            "ablation": Study("ablation", self.ablation, PAPER_TARGETS, first, self.ablation_seeds),
            "lost": Study("lost", self.lost_ideas, PAPER_TARGETS, (self.lost_track,), self.ablation_seeds),
            "generalisation": Study("generalisation", (self.recommended,), self.new_targets + PAPER_TARGETS[:1],
                                    self.new_tracks + first, self.ablation_seeds),
            "teacher": Study("teacher", ("paper",), PAPER_TARGETS[:1], self.tracks, self.teacher_seeds,
                             mode="teacher"),
        }


def readme_learning(plan: Plan, runs: dict[str, list[dict[str, Any]]]) -> str:
    """The README's learning block: good runs of ``paper`` and the recommended variant
    per target and track, and the paper's observations in numbers."""
    repro = group(runs["reproduction"], "target", "track")
    rec = group(runs["recommended"], "target", "track")

    def cell(rows: list[dict[str, Any]]) -> str:
        s = summarise(rows)
        return f"{s['good']}/{s['runs']} ({_pct(s['good'], s['runs'])})"

    tracks = [RunSpec(track=tr).load_track().name for tr in plan.tracks]
    rows = [(t, tr, cell(repro.get((t, tr), [])), cell(rec.get((t, tr), [])))
            for t in PAPER_TARGETS for tr in tracks]
    soft = [r for r in runs["reproduction"] if r["target"] == PAPER_TARGETS[-1]]
    hard = [r for r in runs["reproduction"] if r["target"] == PAPER_TARGETS[0] and r["track"] == tracks[0]]
    gen = [summarise(v) for (t, tr), v in group(runs["generalisation"], "target", "track").items()
           if not (t in PAPER_TARGETS and tr in tracks)]
    lines = [
        f"From `djsm results --seeds {plan.seeds} --ablation-seeds {plan.ablation_seeds} --baseline-seeds "
        f"{plan.baseline_seeds} --readme README.md` (the whole page, its figures and every run are in "
        "[docs/results.md](docs/results.md)); good runs per target and track, every variant with the same "
        "training budget (a lap without an unknown state, two laps, or 300 s):",
        "",
        table(rows, ("target", "track", "`paper`", f"`{canonical(plan.recommended)}` (default)")),
        "",
        f"* `paper` with the soft target `{PAPER_TARGETS[-1]}` formed no (−)hypothesis in "
        f"{sum(not r['negative'] for r in soft)} of {len(soft)} runs.",
        f"* `paper` with `{PAPER_TARGETS[0]}` on the {tracks[0]} completed training (a lap without an unknown "
        f"state) within two laps in {summarise(hard)['within_two_laps']} of {len(hard)} runs.",
    ]
    if gen:
        rates = [g["good_rate"] * 100 for g in gen]
        spread = f"{min(rates):.0f}%" if min(rates) == max(rates) else f"{min(rates):.0f}% to {max(rates):.0f}%"
        lines.append(f"* On the tracks and targets the project was never tuned on, `{canonical(plan.recommended)}` is good in "
                     f"{spread} of runs ({len(gen)} target and track pairs, "
                     f"{sum(g['runs'] for g in gen)} runs).")
    return "\n".join(lines)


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


def regenerate(out: Path, plan: Plan, jobs: int, log: Log, machine: dict[str, Any], run: bool = True,
               readme: Path | None = None) -> Path:
    """Run what the store lacks (unless ``run`` is off), then write ``out/results.md``
    and its figures from the stored runs, and the learning block of ``readme``."""
    out.mkdir(parents=True, exist_ok=True)
    fig_dir = out / "results"
    fig_dir.mkdir(exist_ok=True)
    store = RunStore(fig_dir / "runs.jsonl")
    runs = {name: run_study(study, store, jobs, log, run) for name, study in plan.studies().items()}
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


def _baseline_section(plan: Plan, jobs: int, log: Log, fig_dir: Path, run: bool = True) -> str:
    from . import baseline

    rows = []
    parts = []
    cache = fig_dir / "baseline.jsonl"
    done = {}
    if cache.exists():
        for line in cache.read_text().splitlines():
            row = json.loads(line)
            done[_baseline_key(row["method"], row["target"], row["track"], row["seed"], row["budget_s"],
                               row.get("variant", ""))] = row
    for target in PAPER_TARGETS:
        tasks = baseline.make_tasks(target, plan.tracks[0], range(1, plan.baseline_seeds + 1), plan.budgets,
                                    plan.recommended)
        keys = {t: _baseline_key(t.method, t.target, t.track, t.seed, t.budget_s, t.variant) for t in tasks}
        todo = [t for t in tasks if keys[t] not in done]
        if todo and not run:
            log(f"baseline {target}: {len(todo)} runs missing")
            tasks = [t for t in tasks if t not in todo]
        elif todo:
            log(f"baseline {target}: {len(todo)} runs to do")
            for task, row in zip(todo, baseline.map_tasks(todo, jobs)):
                done[keys[task]] = row
                with cache.open("a") as f:
                    f.write(json.dumps(row) + "\n")
        rows = [done[keys[t]] for t in tasks]
        title = f"target {target}, track {plan.tracks[0]}, DJSM variant {canonical(plan.recommended)}"
        parts.append("```\n" + baseline.format_table(baseline.summarise(rows), title) + "\n```")
    return "\n\n".join(parts)


def _page(plan: Plan, runs: dict[str, list[dict[str, Any]]], fig_dir: Path, baseline_text: str,
          machine: dict[str, Any]) -> str:
    rel = fig_dir.name
    repro = group(runs["reproduction"], "variant", "target", "track")
    rec = group(runs["recommended"], "variant", "target", "track")
    figure_good_rates({**repro, **rec}, fig_dir / "good_rate.png", "good runs per variant, target, track")
    figure_training(group(runs["reproduction"] + runs["recommended"], "variant", "target"), fig_dir / "training.png")
    abl = group(runs["ablation"], "variant", "target")
    if abl:
        figure_good_rates(abl, fig_dir / "ablation.png", f"each idea alone and combined (oval, {plan.ablation_seeds} seeds)")
    gen = group(runs["generalisation"], "variant", "target", "track")
    head = ("variant", "target", "track")
    lines = [
        "# Results",
        "",
        "Regenerated by `djsm results` (every figure and table on this page is its output;",
        f"each run is one line of `{rel}/runs.jsonl`). Machine: {machine.get('cores')} cores, "
        f"{machine.get('cpu')}, Python {machine.get('python')}.",
        "",
        "A run trains from the track's home pose until a whole lap passes without an unknown state, or two laps",
        "of progress, or 300 s of simulated time, whichever comes first (the same budget for every variant;",
        "laps count progress along the centreline made within three line widths of it, so a jump of the",
        "nearest centreline point while the robot is off the line is no lap),",
        "then is judged by the design's evaluation: learning frozen, four starts on the line, each must make two",
        "laps within three times the built-in teacher's time without leaving the line.",
        "",
        f"Seeds: {plan.seeds} per target and track in sections 1 and 2, {plan.ablation_seeds} per variant and",
        f"target in the ablation and the generalisation check, {plan.baseline_seeds} per budget in section 3,",
        f"{plan.teacher_seeds} per track in section 4 (`djsm results --seeds {plan.seeds} --ablation-seeds "
        f"{plan.ablation_seeds} --baseline-seeds {plan.baseline_seeds}`).",
        "",
        "## 1. The paper's method, reproduced (variant `paper`)",
        "",
        table(summary_rows(repro), head + SUMMARY_HEADER),
        "",
        f"![good rate]({rel}/good_rate.png)",
        "",
        f"![training time]({rel}/training.png)",
        "",
    ]
    for target in PAPER_TARGETS:
        sel = [r for r in runs["reproduction"] if r["target"] == target]
        lines += [f"Example knowledge bases, target `{target}` (the first three runs):", "",
                  example_tables(sel), ""]
    lines += [
        f"## 2. Beating the paper: variant `{canonical(plan.recommended)}` (`default`)",
        "",
        table(summary_rows(rec), head + SUMMARY_HEADER),
        "",
    ]
    for target in PAPER_TARGETS:
        sel = [r for r in runs["recommended"] if r["target"] == target]
        lines += [f"Example knowledge bases, target `{target}`:", "", example_tables(sel), ""]
    if abl:
        lines += [f"### Each idea, alone and combined (track {plan.tracks[0]})", "",
                  table(summary_rows(abl), ("variant", "target") + SUMMARY_HEADER), "",
                  f"![ablation]({rel}/ablation.png)", "", *idea_effects(abl), ""]
    lost = group(runs["lost"], "variant", "target", "track")
    if lost:
        lines += ["### The lost state: ideas for the 90° corners", "",
                  table(summary_rows(lost), head + SUMMARY_HEADER), ""]
    lines += [
        "### On tracks and targets the project was never tuned on",
        "",
        table(summary_rows(gen), head + SUMMARY_HEADER),
        "",
        "## 3. Against tabular Q-learning at equal budgets of simulated training time",
        "",
        baseline_text,
        "",
        "## 4. Learning from the teacher (variant `paper`, teacher mode)",
        "",
        table(summary_rows(group(runs["teacher"], "variant", "target", "track")), head + SUMMARY_HEADER),
        "",
    ]
    lines += ["What it took and whether the robot moves as the teacher: its move in each of the 16 line "
              "states, asked in work mode after training (medians over the seeds):", "",
              table(teacher_rows(group(runs["teacher"], "variant", "target", "track")),
                    head + ("(+)examples", "(+)hypotheses", "states a rule decides", "states moved as the teacher",
                            "runs moving as the teacher in all 16")), ""]
    lines += ["Example knowledge bases learned from the teacher:", "", example_tables(runs["teacher"], 2), ""]
    return "\n".join(lines)
