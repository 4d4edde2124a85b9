"""The evaluation's starts, each on a robot of its own, one after the other or side by side.

After training the robot's knowledge base is saved in its flash file; each of the four
starts of DESIGN section 5 then runs on a fresh robot booted from a copy of that file,
with its sensors' noise seeded from the run's seed and the start's index.  That is
what a lab with four robots flashed from one image would do, and it makes every start
a function of its own inputs alone: the starts may run one after the other or side
by side, and the run's JSON is the same either way.

================  ==========================================================
where             how the starts run
================  ==========================================================
``subprocess``,   side by side: each start with a firmware process of its
``avr``           own, driven in step, half from this process and half from
                  a forked copy, unless something watches every tick (a log,
                  a dashboard): then one after the other here
``inprocess``     one after the other, each on its own in-process board (a
                  sweep already keeps every core busy)
a device / URL    one robot: the starts one after the other on it, put into
                  work mode before each (its state goes on from start to start)
================  ==========================================================

Side by side, a host thread drives its starts in step (:func:`run_in_step`): each
tick it sends every robot its SENSORS, then takes the DRIVEs in turn and steps each
world.  The robots compute side by side while the host waits for the first reply,
and the other replies are waiting when it asks for them.  The host's tick (the
world's step, the framing, the pty writes) is what bounds the evaluation, while the
robots use little CPU, so with two cores the work is split in two
(:func:`run_in_halves`): a forked copy of this process drives the second half of
the robots, this process the first, and the copy sends back only its results.  A
fork needs nothing pickled but those results, and each half pays no GIL: with a
thread per start, the threads handing the GIL to each other around every read and
write of their ptys cost the host twice the CPU of one thread doing all the work
(README, *Speed*).  Neither end of these ptys spins: four boards polling their
ports between ticks would take the cores from the host's work.

For ``subprocess`` a run starts the robots of its starts ahead (:class:`StartRobots`):
one rack of boards (a process per board, forked after one Python start-up) spawned
just before the run's own robot, so that its imports and first boot overlap that
robot's start-up and config upload rather than training's lockstep (which they
slowed when spawned after the upload), and so that one start-up, not four, competes
with the run's own robot's for the cores.  Once the trained flash is saved each
board is flashed as a real one is: its EEPROM file written with a copy of the image
while it sits idle, then the reset pin pulled
(:meth:`~host.runtime.firmware_process.FirmwareRack.reset`), so it boots from that
image exactly as a robot started on it would.  Each start's link is the one of that
boot: its counters are those of a robot started on the copy.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pickle
import shutil
import signal
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from protocol import Drive, FirmwareConfig, Mode, Source
from sim import LineWorld, Observation, Track, WorldConfig
from sim.evaluation import evaluation_starts

from host.errors import LinkError
from host.lab.evaluation import JudgedController, StartInProgress, judge_one
from host.runtime import avr
from host.runtime.firmware_process import FirmwareProcess, FirmwareRack, firmware_link
from host.runtime.link import Link, LinkStats
from host.runtime.session import KbSnapshot, Session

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
        return _judge_start(job, link, on_tick)


def _working(job: StartJob, link: Link) -> tuple[LineWorld, Session]:
    """A world of its own and the session of ``job``'s robot on ``link``, in work mode."""
    world = LineWorld(job.track, job.world_config)
    session = Session(link, world, job.track)
    session.config_crc = job.config_crc
    session.follow_kb(job.kb)
    session.set_mode(Mode.WORK)
    return world, session


def _judge_start(job: StartJob, link: Link, on_tick: TickCallback | None) -> dict[str, Any]:
    world, session = _working(job, link)
    pose = evaluation_starts(job.track)[job.index]
    start = judge_one(world, job.config, controller_of(session, on_tick), pose, seed=job.seed)
    session.set_mode(Mode.IDLE)
    link.drain()
    return {"start": start, "link": link.stats.as_json()}


def start_flash(workdir: Path, index: int) -> Path:
    """Where start ``index`` (from 0) keeps its robot's flash file in ``workdir``."""
    return workdir / f"start-{index + 1}.flash"


class StartRobots:
    """The firmware model boards of a run's starts, spawned ahead of the evaluation as
    one rack (:class:`~host.runtime.firmware_process.FirmwareRack`): a process per
    board, forked after one Python start-up, so that they do not slow the start-up of
    the run's own robot, which boots at the same time.

    Spawned at construction, not waited for; :func:`start_jobs` waits for their first
    boot before it writes their flash files, and :func:`run_starts` resets them into
    the trained image.  A ``with`` block (or :meth:`close`) stops them all."""

    def __init__(self, workdir: Path, count: int) -> None:
        # Neither end spins: four boards and the host that drives them share the cores.
        self.rack = FirmwareRack([start_flash(workdir, i) for i in range(count)], spin_s=0.0, spin_us=0)
        self.rack.spawn()

    def booted(self) -> None:
        """Wait for each robot's first boot (its factory flash formatted, its reset pin
        watched): from then on its flash file may be written."""
        if not self.rack.hellos:
            self.rack.boot()

    def reset(self) -> list[Link]:
        """Pull every robot's reset pin: the links of their new boots, in start order."""
        self.booted()
        return self.rack.reset()

    def close(self) -> None:
        self.rack.stop()

    def __enter__(self) -> "StartRobots":
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


def is_watched(on_tick: TickCallback | None, attach: Callable[[Link], None] | None) -> bool:
    """Whether something in this process watches every tick of a run (a log, a
    dashboard): then its starts run here, one after the other."""
    return on_tick is not None or attach is not None


def side_by_side(where: str, starts: int, watched: bool) -> bool:
    """Whether the starts of a run on ``where`` run side by side (see the module's table)."""
    return starts > 1 and where in SIDE_BY_SIDE and not watched


def start_jobs(where: str, flash: Path, workdir: Path, track: Track, world_config: WorldConfig,
               config: FirmwareConfig, kb: KbSnapshot, config_crc: int, seeds: Sequence[int],
               robots: StartRobots | None = None) -> list[StartJob]:
    """A job per start (``seeds``: their sensor-noise seeds), each with its own copy of
    the trained robot's ``flash`` in ``workdir`` (for ``robots`` started ahead, the
    files they boot from)."""
    if robots is not None:
        robots.booted()  # a robot's first boot writes its file: the copy must come after it
    jobs = []
    for index, seed in enumerate(seeds):
        copy = start_flash(workdir, index)
        shutil.copyfile(flash, copy)
        jobs.append(StartJob(index, where, str(copy), track, world_config, config, kb, config_crc, seed))
    return jobs


def run_starts(jobs: Sequence[StartJob], on_tick: TickCallback | None = None,
               attach: Callable[[Link], None] | None = None,
               robots: StartRobots | None = None) -> tuple[list[dict[str, Any]], LinkStats]:
    """Every start's JSON in order, and the counters of all their links together.

    Side by side where the firmware is its own process and nothing watches the ticks
    (the watchers live in this process), on ``robots`` when they were started ahead;
    otherwise one after the other."""
    if side_by_side(jobs[0].where, len(jobs), is_watched(on_tick, attach)):
        if robots is not None:
            done = run_in_halves(jobs, robots.reset())
        else:
            with contextlib.ExitStack() as stack:
                done = run_in_halves(jobs, _boot_robots(jobs, stack))
    else:
        done = [run_start(job, on_tick, attach) for job in jobs]
    return [d["start"] for d in done], LinkStats.total(LinkStats(**d["link"]) for d in done)


def _boot_robots(jobs: Sequence[StartJob], stack: contextlib.ExitStack) -> list[Link]:
    """A robot per job booted from its flash, all spawned before any boot is awaited;
    ``stack`` stops them."""
    procs = []
    for job in jobs:
        command = (lambda device, path: avr.command(device, path)) if job.where == "avr" else None
        proc = FirmwareProcess(job.flash, command=command, spin_s=0.0, spin_us=0 if command is None else None)
        stack.callback(proc.stop)
        proc.spawn()
        procs.append(proc)
    return [proc.boot() for proc in procs]


def run_in_step(jobs: Sequence[StartJob], links: Sequence[Link]) -> list[dict[str, Any]]:
    """Each job's start on its robot (``links``, in job order), all driven in step from
    this thread: each tick sends every robot its SENSORS first, then takes the DRIVEs
    in turn and steps each world.  The robots compute side by side while the host
    waits for the first reply, and the later replies are there when it asks.  Each
    robot sees exactly the frames it would see alone: ``{"start": ..., "link": ...}``
    per job, as :func:`run_start` gives."""
    runs: list[tuple[Session, StartInProgress]] = []
    for job, link in zip(jobs, links, strict=True):
        world, session = _working(job, link)
        pose = evaluation_starts(job.track)[job.index]
        runs.append((session, StartInProgress(world, job.config, pose, job.seed)))
    active = [run for run in runs if not run[1].done]
    while active:
        ticks = [session.begin_tick(start.observation) for session, start in active]
        for (session, start), tick in zip(active, ticks):
            drive = session.finish_tick(tick)
            start.advance(drive.pwm_left, drive.pwm_right, drive.source == Source.HYPOTHESIS)
        active = [run for run in active if not run[1].done]
    done = []
    for session, start in runs:
        session.set_mode(Mode.IDLE)
        session.link.drain()
        done.append({"start": start.result(), "link": session.link.stats.as_json()})
    return done


def host_cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_in_halves(jobs: Sequence[StartJob], links: Sequence[Link], cores: int | None = None) -> list[dict[str, Any]]:
    """:func:`run_in_step` with the host's work split over two cores: a forked copy of
    this process drives the second half of the robots in step while this one drives
    the first half.  The host's tick (the world's step, the framing, the pty writes)
    is what bounds the evaluation, and the robots use little CPU, so one host thread
    leaves the second core idle.  A fork shares everything already made (the links,
    the jobs) and sends back only its results, pickled, so they are exactly the
    objects :func:`run_in_step` would have returned here.  With one core (``cores``;
    None: :func:`host_cores`), or one robot, all is driven here."""
    half = len(jobs) // 2
    if half == 0 or (host_cores() if cores is None else cores) < 2 or not hasattr(os, "fork"):
        return run_in_step(jobs, links)
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the copy: its half, its results down the pipe, and out without cleaning up the parent's things
        code = 1
        try:
            os.close(read_end)
            try:
                reply: tuple[bool, Any] = (True, run_in_step(jobs[half:], links[half:]))
            except BaseException as exc:  # noqa: BLE001 - reported to the parent, raised there
                reply = (False, f"{type(exc).__name__}: {exc}")
            with os.fdopen(write_end, "wb") as pipe:
                pipe.write(pickle.dumps(reply))
            code = 0
        finally:
            os._exit(code)  # no atexit, no finalizers: the robots and files are the parent's
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:
        try:
            first = run_in_step(jobs[:half], links[:half])
        except BaseException:
            # This half failed, so the run does: the copy's half goes with it.
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            raise
        data = pipe.read()
    os.waitpid(pid, 0)
    if not data:
        raise LinkError("the process driving the second half of the starts died without a word")
    ok, second = pickle.loads(data)
    if not ok:
        raise LinkError(f"the second half of the starts failed: {second}")
    return [*first, *second]
