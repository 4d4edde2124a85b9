"""The evaluation's starts, each on a robot of its own, one after the other or side by side.

After training the robot's knowledge base is saved in its flash file; each of the four
starts of DESIGN section 5 then runs on a fresh robot booted from a copy of that file,
with its sensors' noise seeded from the run's seed and the start's index.  That is
what a lab with four robots flashed from one image would do, and it makes every start
a function of its own inputs alone: the starts may run one after the other or side
by side on the cores, and the run's JSON is the same either way.

================  ==========================================================
where             how the starts run
================  ==========================================================
``subprocess``,   side by side, a worker process per core, each start with a
``avr``           firmware process of its own, unless something watches every
                  tick (a log, a dashboard): then one after the other here
``inprocess``     one after the other, each on its own in-process board (a
                  sweep already keeps every core busy)
a device / URL    one robot: the starts one after the other on it, put into
                  work mode before each (its state goes on from start to start)
================  ==========================================================
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from protocol import Drive, FirmwareConfig, Mode, Source
from sim import LineWorld, Observation, Track, WorldConfig
from sim.evaluation import evaluation_starts

from host.lab.evaluation import JudgedController, judge_one
from host.lab.pool import map_ordered
from host.runtime.firmware_process import firmware_link
from host.runtime.link import Link, LinkStats
from host.runtime.session import KbSnapshot, Session
from host.runtime.transports import pty

#: What watches every control tick of a run: (phase, session, observation, drive).
TickCallback = Callable[[str, Session, Observation, Drive], None]

#: Where the starts can run side by side: the firmware is a process of its own.
SIDE_BY_SIDE = ("subprocess", "avr")


def start_seeds(seed: int, track: Track) -> list[int]:
    """The sensor-noise seed of each evaluation start of a run seeded ``seed``."""
    return [1000 * seed + index + 1 for index in range(len(evaluation_starts(track)))]


@dataclasses.dataclass(frozen=True)
class StartJob:
    """One evaluation start on a robot of its own: all it needs, nothing shared."""

    index: int
    where: str
    flash: str  # this start's copy of the trained robot's flash file
    track: Track
    world_config: WorldConfig
    config: FirmwareConfig
    kb: KbSnapshot  # what the robot knows, restored should it reboot mid-start
    config_crc: int
    seed: int


def controller_of(session: Session, on_tick: TickCallback | None = None) -> JudgedController:
    """A session's tick as the evaluation's controller: PWM, and whether a rule drove."""

    def controller(obs: Observation) -> tuple[int, int, bool]:
        drive = session.tick(obs)
        if on_tick:
            on_tick("evaluation", session, obs, drive)
        return drive.pwm_left, drive.pwm_right, drive.source == Source.HYPOTHESIS

    return controller


def run_start(job: StartJob, on_tick: TickCallback | None = None,
              attach: Callable[[Link], None] | None = None) -> dict[str, Any]:
    """Boot a robot from ``job.flash``, judge the start, and return its JSON and the
    counters of its link (``{"start": ..., "link": ...}``)."""
    with firmware_link(job.where, job.flash, attach) as link:
        world = LineWorld(job.track, job.world_config)
        session = Session(link, world, job.track)
        session.config_crc = job.config_crc
        session.follow_kb(job.kb)
        session.set_mode(Mode.WORK)
        pose = evaluation_starts(job.track)[job.index]
        start = judge_one(world, job.config, controller_of(session, on_tick), pose, seed=job.seed)
        session.set_mode(Mode.IDLE)
        link.drain()
        return {"start": start, "link": link.stats.as_json()}


def _run_start_beside_others(job: StartJob) -> dict[str, Any]:
    """:func:`run_start` in a worker process whose siblings run starts too: its pty
    waits in ``select`` without spinning first (on 2 cores, hosts that spin side by
    side take the cores their firmware processes need: a default run over the pty took
    about twice as long, `djsm bench`'s ``run_wall_s``)."""
    pty.SPIN_S = 0.0  # this worker process's own setting
    return run_start(job)


def start_jobs(where: str, flash: Path, workdir: Path, track: Track, world_config: WorldConfig,
               config: FirmwareConfig, kb: KbSnapshot, config_crc: int, seeds: Sequence[int]) -> list[StartJob]:
    """A job per start (``seeds``: their sensor-noise seeds), each with its own copy of
    the trained robot's ``flash`` in ``workdir``."""
    jobs = []
    for index, seed in enumerate(seeds):
        copy = workdir / f"start-{index + 1}.flash"
        shutil.copyfile(flash, copy)
        jobs.append(StartJob(index, where, str(copy), track, world_config, config, kb, config_crc, seed))
    return jobs


def run_starts(jobs: Sequence[StartJob], on_tick: TickCallback | None = None,
               attach: Callable[[Link], None] | None = None) -> tuple[list[dict[str, Any]], LinkStats]:
    """Every start's JSON in order, and the counters of all their links together.

    Side by side where the firmware is its own process and nothing watches the ticks
    (the watchers live in this process); otherwise one after the other."""
    watched = on_tick is not None or attach is not None
    workers = min(len(jobs), os.cpu_count() or 1)
    if workers > 1 and jobs[0].where in SIDE_BY_SIDE and not watched:
        # A worker per core, not per start: each start is two processes in lockstep,
        # and more of them than cores only queue for the CPU.
        done = map_ordered(_run_start_beside_others, jobs, workers)
    else:
        done = [run_start(job, on_tick, attach) for job in jobs]
    return [d["start"] for d in done], LinkStats.total(LinkStats(**d["link"]) for d in done)
