"""The evaluation's starts give the same JSON wherever and however their robots boot.

Side by side, the starts of a run over the pty are driven in step by one host thread, on robots
started ahead and reset into the trained flash (host.lab.starts); one after the other,
each start boots a robot of its own.  Both must be the same robots: the same start
JSON, the same link counters.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from host.lab.experiment import RunSpec, run_experiment, start_robots_ahead
from host.lab.starts import StartRobots, run_starts, side_by_side, start_jobs, start_seeds
from host.runtime.firmware_process import FirmwareProcess, FirmwareRack, InProcessFirmware
from host.runtime.session import Session, read_kb
from protocol import FirmwareConfig, Hello, HelloReq
from sim import LineWorld, WorldConfig, load_track
from paths import RING

pytestmark = pytest.mark.slow  # robots over ptys, each start driven for its laps

SPEC = RunSpec(seed=2, track=RING, max_train_s=30)


def _trained(tmp_path: Path) -> tuple[Path, FirmwareConfig, object, int]:
    """A flash file trained by a short run, its config, its base and its config_crc."""
    flash = tmp_path / "robot.flash"
    run_experiment(SPEC, where="inprocess", flash=str(flash))
    fw = InProcessFirmware(flash)
    try:
        kb = read_kb(fw.link)
        crc = fw.link.ask(HelloReq(), Hello).config_crc
    finally:
        fw.__exit__()
    return flash, SPEC.firmware_config(), kb, crc


def test_starts_on_robots_started_ahead_are_the_starts_booted_in_turn(tmp_path: Path) -> None:
    flash, config, kb, crc = _trained(tmp_path)
    track = load_track(RING)
    seeds = start_seeds(SPEC.seed, track)
    ahead, in_turn = tmp_path / "ahead", tmp_path / "in-turn"
    ahead.mkdir(), in_turn.mkdir()
    with StartRobots(ahead, len(seeds)) as robots:
        jobs = start_jobs("subprocess", flash, ahead, track, WorldConfig(), config, kb, crc, seeds, robots)
        side, side_link = run_starts(jobs, robots=robots)
    jobs = start_jobs("subprocess", flash, in_turn, track, WorldConfig(), config, kb, crc, seeds)
    watched: list[str] = []
    one_by_one, one_link = run_starts(jobs, on_tick=lambda phase, *_: watched.append(phase))
    assert watched and set(watched) == {"evaluation"}, "a watched evaluation runs here, one start after another"
    assert side == one_by_one
    assert side_link == one_link and side_link.frames_tx > 1000 and side_link.retries == 0


def test_robots_are_started_ahead_only_where_their_starts_run_side_by_side(tmp_path: Path) -> None:
    track = load_track(RING)
    assert side_by_side("subprocess", 4, watched=False) and side_by_side("avr", 4, watched=False)
    assert not side_by_side("subprocess", 4, watched=True) and not side_by_side("inprocess", 4, watched=False)
    assert start_robots_ahead("inprocess", tmp_path, track, watched=False) is None
    assert start_robots_ahead("avr", tmp_path, track, watched=False) is None  # the C firmware has no reset pin
    assert start_robots_ahead("subprocess", tmp_path, track, watched=True) is None
    robots = start_robots_ahead("subprocess", tmp_path, track, watched=False)
    assert robots is not None
    with robots:
        assert len(robots.rack.flash_paths) == 4
        robots.booted()
        assert len(robots.rack.hellos) == 4
    assert robots.rack.proc is None and robots.rack.ptys == [], "closed, the rack is stopped"


def test_a_session_on_a_reset_robot_sees_no_reboot(tmp_path: Path) -> None:
    """The HELLO of the reset is the boot the start's link begins with, not a reboot mid-start."""
    flash, config, kb, crc = _trained(tmp_path)
    track = load_track(RING)
    with StartRobots(tmp_path, 1) as robots:
        start_jobs("subprocess", flash, tmp_path, track, WorldConfig(), config, kb, crc, [1], robots)
        (link,) = robots.reset()
        session = Session(link, LineWorld(track), track)
        session.config_crc = crc
        assert read_kb(link) == kb
        session.follow_kb(kb)
        assert session.reboots == []


def test_a_run_spawns_its_starts_robots_before_its_own(monkeypatch: pytest.MonkeyPatch) -> None:
    """Their imports then overlap the run's own robot's start-up, not training's lockstep;
    the starts still run on them (reset, not booted anew) and the run's JSON is the same."""
    spawned: list[str] = []
    spawn, spawn_rack = FirmwareProcess.spawn, FirmwareRack.spawn

    def recorded(proc: FirmwareProcess) -> None:
        spawned.append("run")
        spawn(proc)

    def recorded_rack(rack: FirmwareRack) -> None:
        spawned.append(f"rack of {len(rack.flash_paths)}")
        spawn_rack(rack)

    monkeypatch.setattr(FirmwareProcess, "spawn", recorded)
    monkeypatch.setattr(FirmwareRack, "spawn", recorded_rack)
    spec = dataclasses.replace(SPEC, max_train_s=5)
    over_pty = run_experiment(spec, where="subprocess")
    assert spawned == ["rack of 4", "run"]
    in_process = run_experiment(spec, where="inprocess")
    for run in (over_pty, in_process):
        run.pop("timing")
    assert over_pty == in_process
