"""Starts driven in step from one host thread are the starts driven one by one.

host.lab.starts drives the evaluation robots of a run over the pty in step: every
robot gets its SENSORS, then each DRIVE is taken in turn.  In process the same code
runs over in-memory boards (each pumped when its reply is awaited), so the claim
"each robot sees exactly the frames it would see alone" is checked here without ptys.
"""

from __future__ import annotations

from pathlib import Path

from host.lab.experiment import RunSpec, run_experiment
from host.lab.starts import run_in_step, run_start, start_jobs, start_seeds
from host.runtime.firmware_process import InProcessFirmware
from host.runtime.link import Link
from host.runtime.session import read_kb
from protocol import Hello, HelloReq, Ping, Pong
from sim import WorldConfig, load_track
from paths import RING

SPEC = RunSpec(seed=3, track=RING, max_train_s=30)


def test_starts_in_step_give_the_json_and_counters_of_starts_one_by_one(tmp_path: Path) -> None:
    flash = tmp_path / "robot.flash"
    run_experiment(SPEC, where="inprocess", flash=str(flash))
    with InProcessFirmware(flash) as link:
        kb, crc = read_kb(link), link.ask(HelloReq(), Hello).config_crc
    track = load_track(RING)
    seeds = start_seeds(SPEC.seed, track)
    config = SPEC.firmware_config()
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    alone = [run_start(job) for job in start_jobs("inprocess", flash, tmp_path / "a", track, WorldConfig(),
                                                  config, kb, crc, seeds)]
    jobs = start_jobs("inprocess", flash, tmp_path / "b", track, WorldConfig(), config, kb, crc, seeds)
    boards = [InProcessFirmware(job.flash) for job in jobs]
    try:
        in_step = run_in_step(jobs, [b.link for b in boards])
    finally:
        for board in boards:
            board.__exit__()
    assert in_step == alone
    assert len({s["start"]["sim_seconds"] for s in in_step}) > 1, "the starts end at different ticks"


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
