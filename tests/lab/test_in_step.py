"""Starts driven in step from one host thread are the starts driven one by one.

host.lab.starts drives the evaluation robots of a run over the pty in step: every
robot gets its SENSORS, then each DRIVE is taken in turn.  In process the same code
runs over in-memory boards (each pumped when its reply is awaited), so the claim
"each robot sees exactly the frames it would see alone" is checked here without ptys;
so is the split of that work between this process and a forked copy of it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from host.lab.experiment import RunSpec, run_experiment
from host.errors import LinkError
from host.lab.starts import StartJob, run_in_halves, run_in_step, run_start, start_jobs, start_seeds
from host.runtime.firmware_process import InProcessFirmware
from host.runtime.link import Link
from host.runtime.session import read_kb
from protocol import Hello, HelloReq, Ping, Pong
from sim import WorldConfig, load_track
from paths import RING

SPEC = RunSpec(seed=3, track=RING, max_train_s=30)


def _jobs(tmp_path: Path, name: str) -> list[StartJob]:
    """The jobs of the starts of a short run's trained flash, their files in ``name``."""
    flash = tmp_path / "robot.flash"
    if not flash.exists():
        run_experiment(SPEC, where="inprocess", flash=str(flash))
    with InProcessFirmware(flash) as link:
        kb, crc = read_kb(link), link.ask(HelloReq(), Hello).config_crc
    track = load_track(RING)
    (tmp_path / name).mkdir()
    return start_jobs("inprocess", flash, tmp_path / name, track, WorldConfig(), SPEC.firmware_config(), kb, crc,
                      start_seeds(SPEC.seed, track))


def _on_boards(jobs: list[StartJob], drive: Callable[[list[StartJob], list[Link]], list[dict[str, Any]]]) \
        -> list[dict[str, Any]]:
    boards = [InProcessFirmware(job.flash) for job in jobs]
    try:
        return drive(jobs, [b.link for b in boards])
    finally:
        for board in boards:
            board.__exit__()


def test_starts_in_step_give_the_json_and_counters_of_starts_one_by_one(tmp_path: Path) -> None:
    alone = [run_start(job) for job in _jobs(tmp_path, "a")]
    in_step = _on_boards(_jobs(tmp_path, "b"), run_in_step)
    assert in_step == alone
    assert len({s["start"]["sim_seconds"] for s in in_step}) > 1, "the starts end at different ticks"
    # Half of them driven by a forked copy of this process: the same objects, in start order.
    halves = _on_boards(_jobs(tmp_path, "c"), lambda jobs, links: run_in_halves(jobs, links, cores=2))
    assert halves == alone


@pytest.mark.parametrize("broken", [0, 3])
def test_a_start_that_fails_in_either_half_fails_the_starts(tmp_path: Path, broken: int) -> None:
    jobs = _jobs(tmp_path, "a")
    jobs[broken] = dataclasses.replace(jobs[broken], index=99)  # no such start: an IndexError where it runs
    want = IndexError if broken < len(jobs) // 2 else LinkError
    with pytest.raises(want) as raised:
        _on_boards(jobs, lambda jobs, links: run_in_halves(jobs, links, cores=2))
    if want is LinkError:
        assert "IndexError" in str(raised.value), "the copy says what failed there"


def test_requests_out_on_several_links_at_once_are_each_answered(tmp_path: Path) -> None:
    boards = [InProcessFirmware(tmp_path / f"{i}.flash") for i in range(3)]
    try:
        links: list[Link] = [b.link for b in boards]
        pending = [link.send_request(Ping(i), lambda m, i=i: m == Pong(i)) for i, link in enumerate(links)]
        assert [link.finish_request(p, "PONG") for link, p in zip(links, pending)] == [Pong(0), Pong(1), Pong(2)]
        assert all(link.stats.retries == 0 and link.stats.frames_tx == 1 for link in links)
    finally:
        for board in boards:
            board.__exit__()
