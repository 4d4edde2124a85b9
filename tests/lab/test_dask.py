"""Runs on a Dask cluster (``--dask``) are the runs of ``--jobs``, one for one, even when
a worker is lost half-way; a bad address is one clear error before anything starts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

import pytest

from host import cli
from host.lab import engines
from host.lab.baseline import make_tasks
from host.lab.engines import DaskEngine
from host.lab.experiment import RunSpec
from host.lab.pages import _baseline_section
from host.lab.pool import OnDone, Processes, Result
from host.lab.store import RunStore
from host.lab.studies import CONTROL_TRAIN_S, Plan, Study, run_studies, run_study
from host.lab.sweep import map_runs, seed_specs
from paths import REPO, RING

T = TypeVar("T")
DASK = str(Path(sys.executable).with_name("dask"))
SWEEP = ["sweep", "--target", "P2", "--track", RING, "--max-train-s", "10", "--quiet"]


@pytest.fixture(scope="module", autouse=True)
def resource_tracker() -> None:
    """A ``local:N`` cluster spawns its workers, which starts multiprocessing's resource
    tracker once per process: started before the tests, it is no leak of any of them."""
    from multiprocessing import resource_tracker as tracker

    tracker.ensure_running()


def without_timing(run: dict[str, Any]) -> dict[str, Any]:
    """What a run reports less its wall-clock part."""
    return {k: v for k, v in run.items() if k not in ("timing", "wall_s")}


def djsm(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "host.cli", *args], capture_output=True, text=True, timeout=300,
                          stdin=subprocess.DEVNULL, cwd=REPO)


def as_stored(run: dict[str, Any]) -> dict[str, Any]:
    """A run less its wall-clock part, as its JSON reads back (tuples become lists)."""
    return json.loads(json.dumps(without_timing(run)))


#: The seeds of the sweeps here: two rounds of runs on two workers.
SEEDS = 4


@pytest.fixture(scope="module")
def jobs_sweep(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The JSON of ``djsm sweep --jobs 2`` over seeds 1..SEEDS: the runs each engine here is
    held to, made once for the module (the sweep on a cluster and the one that loses a
    worker both compare against them)."""
    jobs = tmp_path_factory.mktemp("jobs") / "jobs.json"
    p = djsm(*SWEEP, "--seeds", str(SEEDS), "--jobs", "2", "--json", str(jobs))
    assert p.returncode == 0, p.stderr
    return json.loads(jobs.read_text())  # type: ignore[no-any-return]


@pytest.mark.slow
def test_sweep_on_a_local_cluster_gives_the_runs_of_jobs(tmp_path: Path, jobs_sweep: dict[str, Any]) -> None:
    dask = tmp_path / "dask.json"
    p = djsm(*SWEEP, "--seeds", str(SEEDS), "--dask", "local:2", "--json", str(dask))
    assert p.returncode == 0, p.stderr
    assert "on dask local:2" in p.stdout
    a, b = jobs_sweep, json.loads(dask.read_text())
    assert b["timing"]["engine"] == "dask local:2" and a["timing"]["engine"] == "processes:2"
    assert b["timing"]["jobs"] == 2
    assert [r["seed"] for r in b["runs"]] == [1, 2, 3, 4]
    assert b["good_rate"] == a["good_rate"]
    assert [without_timing(r) for r in b["runs"]] == [without_timing(r) for r in a["runs"]]
    rest = lambda out: {k: v for k, v in out.items() if k not in ("timing", "runs")}  # noqa: E731
    assert rest(b) == rest(a)


class Cluster:
    """A real ``dask scheduler`` and ``dask worker`` processes (no nanny: a killed worker
    stays dead, as a lost machine does), ended by the test that started them."""

    def __init__(self, tmp: Path, workers: int) -> None:
        file = tmp / "scheduler.json"
        self.log = (tmp / "cluster.log").open("w")
        self.scheduler = self._start("scheduler", "--host", "127.0.0.1", "--port", "0",
                                     "--dashboard-address", ":0", "--scheduler-file", str(file))
        self.workers: list[subprocess.Popen[bytes]] = []
        deadline = time.monotonic() + 60
        while not (file.exists() and file.read_text().strip()):
            assert time.monotonic() < deadline and self.scheduler.poll() is None, "the scheduler did not start"
            time.sleep(0.1)
        time.sleep(0.2)  # written whole by now
        self.address: str = json.loads(file.read_text())["address"]
        self.workers = [self._start("worker", self.address, "--nthreads", "1", "--no-nanny",
                                    "--dashboard-address", ":0") for _ in range(workers)]

    def _start(self, *args: str) -> subprocess.Popen[bytes]:
        return subprocess.Popen([DASK, *args], cwd=REPO, stdout=self.log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)

    def close(self) -> None:
        for proc in [*self.workers, self.scheduler]:  # workers first: they hang waiting for a gone scheduler
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=30)
        self.log.close()


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    c = Cluster(tmp_path, workers=2)
    try:
        yield c
    finally:
        c.close()


@pytest.mark.slow
def test_a_lost_worker_s_runs_are_run_again_with_the_same_results(cluster: Cluster,
                                                                jobs_sweep: dict[str, Any]) -> None:
    # The runs of SWEEP, two rounds on two workers: when the first ends, both hold one.
    specs = seed_specs(RunSpec(target="P2", track=RING, max_train_s=10.0), range(1, SEEDS + 1))
    lost: list[tuple[str, int]] = []
    with DaskEngine.open(cluster.address, timeout_s=60) as engine:
        assert isinstance(engine, DaskEngine)
        engine.client.wait_for_workers(2, timeout=60)
        pids = engine.client.run(os.getpid)
        assert sorted(pids.values()) == sorted(w.pid for w in cluster.workers)
        done = []

        def kill_one(run: dict[str, Any]) -> None:
            done.append(run["seed"])
            if lost:
                return
            # After the first run: the runs a worker holds now are lost with it.
            busy = {addr: len(keys) for addr, keys in engine.client.processing().items() if keys}
            victim = max(busy, key=lambda a: busy[a])
            os.kill(pids[victim], signal.SIGKILL)
            lost.append((victim, busy[victim]))

        runs = map_runs(specs, engine, kill_one)
        assert len(engine.client.scheduler_info()["workers"]) == 1, "the killed worker stays gone"
    assert lost and lost[0][1] >= 1, "the killed worker held a run"
    seeds = list(range(1, SEEDS + 1))
    assert sorted(done) == seeds, "each run reported once"
    assert [r["seed"] for r in runs] == seeds
    # The same runs as the sweep on --jobs 2 of the same specs.
    assert [as_stored(r) for r in runs] == [as_stored(r) for r in jobs_sweep["runs"]]


@pytest.mark.parametrize(("command", "address", "said"), [
    ("sweep", "localhost:8786", "is not a Dask address; give tcp://HOST:PORT"),
    ("sweep", "local:0", "give at least 1 worker process"),
    ("sweep", "local:two", "is not a Dask address"),
    ("sweep", "tcp://127.0.0.1:70000", "port 70000 is not one of 1..65535"),
    ("results", "tcp://", "is not a Dask address; give tcp://HOST:PORT (a running dask scheduler) or local:N"),
])
def test_a_bad_address_is_one_clear_error_and_nothing_is_written(
        command: str, address: str, said: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out.json"
    argv = [*SWEEP, "--seeds", "2", "--json", str(out), "--log-dir", str(tmp_path / "logs")] if command == "sweep" \
        else ["results", "--out", str(tmp_path)]
    assert cli.main([*argv, "--dask", address]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"djsm {command}: error: --dask ") and said in err, err
    assert list(tmp_path.iterdir()) == [], "nothing written"


def test_a_scheduler_that_does_not_answer_is_an_error_before_any_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    import socket

    monkeypatch.setattr(engines, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as s:  # a port that was free a moment ago: nobody listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out.json"
    t0 = time.perf_counter()
    assert cli.main([*SWEEP, "--seeds", "2", "--json", str(out), "--dask", f"tcp://127.0.0.1:{port}"]) == 2
    assert time.perf_counter() - t0 < 15
    err = capsys.readouterr().err
    assert err == (f"djsm sweep: error: --dask tcp://127.0.0.1:{port}: no Dask scheduler answered there within 1 s; "
                   f"give {engines.ALLOWED}\n")
    assert not out.exists()


def test_jobs_and_dask_together_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([*SWEEP, "--seeds", "2", "--jobs", "2", "--dask", "local:2"]) == 2
    assert "--jobs 2 and --dask local:2: give one of them" in capsys.readouterr().err


class Recording(Processes):
    """This process's engine, noting every item it is handed."""

    def __init__(self) -> None:
        super().__init__(1)
        self.items: list[Any] = []
        self.maps = 0

    def map(self, fn: Callable[[T], Result], items: Sequence[T], order: Sequence[int],
            on_done: OnDone | None) -> list[Result]:
        self.items += items
        self.maps += 1
        return super().map(fn, items, order, on_done)


def test_a_study_and_the_baseline_go_through_the_engine_they_are_given(tmp_path: Path) -> None:
    engine = Recording()
    study = Study("tiny", ("paper",), ("P2",), (RING,), 2, max_train_s=CONTROL_TRAIN_S)
    store = RunStore(tmp_path / "runs.jsonl")
    runs = run_study(study, store, engine, lambda _: None)
    assert engine.items == study.specs() and [r["seed"] for r in runs] == [1, 2]
    # The shortest budget: what is checked is which tasks the engine is handed, not their results.
    plan = Plan(baseline_seeds=1, tracks=(RING,), budgets=(1.0,))
    engine.items.clear()
    engine.maps = 0
    _baseline_section(plan, engine, lambda _: None, tmp_path)
    expected = [t for target in ("P2", "P1 OR P2 OR P3 OR P4")
                for t in make_tasks(target, RING, [1], plan.budgets, plan.recommended)]
    assert engine.items == expected
    assert engine.maps == 1, "both targets' baseline runs in one map, so that no core waits for a target's last run"


def test_the_studies_missing_runs_go_to_the_engine_in_one_map_each_once(tmp_path: Path) -> None:
    engine = Recording()
    # Seeds 1 and 2 in both studies, as the ablation shares runs with the other tables.
    a = Study("a", ("paper",), ("P2",), (RING,), 2, max_train_s=CONTROL_TRAIN_S)
    b = Study("b", ("paper",), ("P2",), (RING,), 3, max_train_s=CONTROL_TRAIN_S)
    store = RunStore(tmp_path / "runs.jsonl")
    runs_a, runs_b = run_studies([a, b], store, engine, lambda _: None)
    assert engine.maps == 1 and engine.items == b.specs()
    assert [r["seed"] for r in runs_a] == [1, 2] and [r["seed"] for r in runs_b] == [1, 2, 3]
    # What the store holds is not run again.
    engine.items.clear()
    assert run_studies([b, a], store, engine, lambda _: None) == [runs_b, runs_a]
    assert engine.items == [] and engine.maps == 1


def test_a_plain_djsm_does_not_import_dask() -> None:
    code = ("import sys; from host import cli; cli.main(['variants']); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[-1] == "[]", "dask is imported with --dask only"
