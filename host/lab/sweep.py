"""N independent runs (seeds 1..N) over worker processes, each a pure function of its spec.

Each worker runs the firmware in its own process memory through
``firmware_model.boot`` on an in-memory port (every byte still framed), so a sweep
is as fast as the lockstep loop allows.  ``map_runs`` hands the specs to an engine of
:mod:`host.lab.pool` (worker processes here, or a Dask cluster): a run depends on its
spec alone, so every engine gives the same results, run for run.  A run
writes a session log only when asked (``log_dir``): a sweep of a hundred seeds would
otherwise leave a hundred megabytes behind.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any


from host.lab.experiment import RunSpec, log_meta, run_experiment
from host.lab.pool import Jobs, map_ordered
from host.logs.writer import SessionLog
from host.runtime.firmware_process import in_process_where


def run_log_path(log_dir: str | Path, spec: RunSpec) -> Path:
    """Where a sweep's run of ``spec`` logs in ``log_dir``: one file per seed."""
    return Path(log_dir) / f"djsm-sweep-seed-{spec.seed}.jsonl.gz"


def run_one(spec: RunSpec, log_dir: str | Path | None = None, firmware: str = "auto") -> dict[str, Any]:
    """One run of ``spec`` in this process (a pure function of it); with ``log_dir`` its
    session log there.  ``firmware`` picks the firmware in this process
    (:func:`in_process_where`): the same run whichever it is, only faster or slower."""
    where = in_process_where(firmware)
    if log_dir is None:
        return run_experiment(spec, where=where)
    track = spec.load_track()
    with SessionLog(run_log_path(log_dir, spec), "sweep") as log:
        log.meta(**log_meta(spec, where, track))
        result = run_experiment(spec, where=where, on_tick=log.on_tick, attach=log.attach)
        log.event("result", result=result)
    return result


def map_runs(specs: Sequence[RunSpec], jobs: Jobs,
             on_done: Callable[[dict[str, Any]], None] | None = None,
             log_dir: str | Path | None = None, firmware: str = "auto") -> list[dict[str, Any]]:
    """Run every spec on ``jobs`` (worker processes here, or an open engine); results in
    the order of ``specs``; with ``log_dir`` a log per run there (written by the worker
    that ran it: on a cluster, on that worker's machine); ``firmware`` as :func:`run_one`
    takes it, decided by each worker for itself."""
    return map_ordered(functools.partial(run_one, log_dir=log_dir, firmware=firmware), specs, jobs, on_done)


def firmware_used(runs: Sequence[dict[str, Any]]) -> str:
    """Which firmware ran ``runs`` (``native``, ``model``, or both names where workers differed)."""
    names = {"native" if r.get("timing", {}).get("where") == "native" else "model" for r in runs}
    return "+".join(sorted(names)) or "none"


def seed_specs(base: RunSpec, seeds: Iterable[int]) -> list[RunSpec]:
    return [dataclasses.replace(base, seed=s) for s in seeds]


def sweep_summary(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    good = sum(r["result"] == "good" for r in runs)
    return {"good_rate": good / len(runs) if runs else 0.0, "good": good, "count": len(runs)}


def summary_figure(runs: Sequence[dict[str, Any]], path: str | Path, title: str = "") -> Path:
    """One PNG of a sweep: per seed, the evaluation starts passed (green = good), the
    training time and its HOMEs, and the hypotheses learned per sign."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure  # a sweep that draws nothing does not load matplotlib

    seeds = [r["seed"] for r in runs]
    fig = Figure(figsize=(max(6.0, 0.35 * len(runs) + 3), 6.5), dpi=150, layout="constrained")
    passed, train, hyps = fig.subplots(3, 1, sharex=True)
    colours = ["tab:green" if r["result"] == "good" else "tab:red" for r in runs]
    starts = max([1, *(len(r["evaluation"]["starts"]) for r in runs)])
    passed.bar(seeds, [r["evaluation"]["starts_passed"] for r in runs], color=colours)
    passed.set_ylim(0, starts + 0.2)
    passed.set_ylabel("starts passed\n(green = good)")
    summary = sweep_summary(runs)
    fig.suptitle(f"{title}{': ' if title else ''}{summary['good']}/{summary['count']} good")
    train.bar(seeds, [r["training"]["sim_seconds"] for r in runs],
              color=["tab:blue" if r["training"].get("complete") else "tab:grey" for r in runs])
    for seed, r in zip(seeds, runs):
        train.annotate(str(r["training"]["homes"]), (seed, r["training"]["sim_seconds"]), ha="center",
                       va="bottom", fontsize="x-small")
    from matplotlib.patches import Patch

    train.legend(handles=[Patch(color="tab:blue", label="learning complete (a lap without an unknown state)"),
                          Patch(color="tab:grey", label="stopped by the training budget")],
                 fontsize="x-small", loc="upper right", ncol=2)
    # Headroom above the tallest bar: the legend must not hide the HOMEs written there.
    train.set_ylim(0, 1.45 * max([1e-3, *(r["training"]["sim_seconds"] for r in runs)]))
    train.set_ylabel("training, s")
    train.set_title("robot time of training; the number over a bar is its HOMEs", fontsize="medium")
    width = 0.4
    hyps.bar([s - width / 2 for s in seeds], [len(r["positive"]) for r in runs], width, color="tab:green",
             label="(+) hypotheses")
    hyps.bar([s + width / 2 for s in seeds], [len(r["negative"]) for r in runs], width, color="tab:red",
             label="(-) hypotheses")
    hyps.set_ylabel("hypotheses")
    hyps.set_xlabel("seed")
    hyps.set_xticks(seeds)
    hyps.legend(fontsize="small")
    out = Path(path)
    fig.savefig(out)
    return out
