"""N independent runs (seeds 1..N) over worker processes, each a pure function of its spec.

Each worker runs the firmware in its own process memory through
``firmware_model.boot`` on an in-memory port (every byte still framed), so a sweep
is as fast as the lockstep loop allows.  ``map_runs`` is the only place that knows
about processes: the same list of specs could be mapped by any other engine.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from .experiment import RunSpec, run_experiment


def run_one(spec: RunSpec) -> dict[str, Any]:
    return run_experiment(spec, where="inprocess")


def map_runs(specs: Sequence[RunSpec], jobs: int,
             on_done: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run every spec; results in the order of ``specs``."""
    results: list[dict[str, Any] | None] = [None] * len(specs)
    if jobs <= 1:
        for i, spec in enumerate(specs):
            results[i] = run_one(spec)
            if on_done:
                on_done(results[i])  # type: ignore[arg-type]
    else:
        with cf.ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(run_one, spec): i for i, spec in enumerate(specs)}
            for fut in cf.as_completed(futures):
                results[futures[fut]] = fut.result()
                if on_done:
                    on_done(results[futures[fut]])  # type: ignore[arg-type]
    return [r for r in results if r is not None]


def seed_specs(base: RunSpec, seeds: Iterable[int]) -> list[RunSpec]:
    return [dataclasses.replace(base, seed=s) for s in seeds]


def summarise(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    good = sum(r["result"] == "good" for r in runs)
    return {"good_rate": good / len(runs) if runs else 0.0, "good": good, "count": len(runs)}
