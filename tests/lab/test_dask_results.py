"""``djsm results`` on a Dask cluster stores the runs of ``--jobs``, one for one.

Apart from the other Dask tests (tests/lab/test_dask.py) because it is the longest
of them: under ``pytest -n --dist loadfile`` a file runs on one worker, so the two
files can run side by side.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from host.lab.engines import DaskEngine
from host.lab.pages import regenerate
from host.lab.pool import Processes
from host.lab.studies import Plan
from paths import RING
from test_dask import resource_tracker, without_timing  # noqa: F401 - the fixture is used by name


@pytest.mark.slow
def test_results_on_a_local_cluster_stores_the_runs_of_jobs(tmp_path: Path) -> None:
    # The smallest plan with every kind of run (trained, untrained control, teacher,
    # baseline): the engines, not the studies, are what this compares.  In 10 s of
    # training the default still learns a good robot on every target, and at the
    # baseline's 5 s one DJSM run is good: runs that learned something are compared.
    plan = Plan(seeds=1, ablation_seeds=1, baseline_seeds=1, teacher_seeds=1, tracks=(RING,),
                new_tracks=(), new_targets=("P3",), ablation=("paper",), earlier=(), budgets=(5.0,),
                reflexes=(), teacher_variants=("paper+exact",), max_train_s=10.0)
    stored: dict[str, tuple[list[Any], list[Any]]] = {}
    for name, engine in (("jobs", Processes(2)), ("dask", DaskEngine.open("local:2"))):
        with engine:
            regenerate(tmp_path / name, plan, engine, lambda _: None, {"cores": 2})
        rows = [json.loads(line) for line in (tmp_path / name / "results" / "runs.jsonl").read_text().splitlines()]
        baseline = [json.loads(line)
                    for line in (tmp_path / name / "results" / "baseline.jsonl").read_text().splitlines()]
        stored[name] = ([(r["spec"], without_timing(r["result"])) for r in rows], [without_timing(r) for r in baseline])
    jobs, dask = stored["jobs"], stored["dask"]
    assert len(dask[0]) == len({json.dumps(s, sort_keys=True) for s, _ in dask[0]}) > 10
    key = lambda row: json.dumps(row, sort_keys=True)  # noqa: E731 - the order of appends follows completion
    assert sorted(map(key, dask[0])) == sorted(map(key, jobs[0]))
    assert sorted(map(key, dask[1])) == sorted(map(key, jobs[1]))
