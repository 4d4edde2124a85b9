"""One run of DESIGN section 6: configure, train, evaluate, report, as a pure function.

``run_experiment(spec)`` depends on nothing but its :class:`RunSpec` (and, for a user's
``--port``, the firmware on the other end): the same spec gives the same knowledge
base and the same JSON apart from the ``timing`` block.  Sweeps map it over seeds.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from protocol import (
    Action,
    ConfigImageError,
    ConflictPolicy,
    Drive,
    FirmwareConfig,
    Hello,
    HelloReq,
    KbClear,
    KbSave,
    Mode,
    Source,
    TargetExpressionError,
    Telemetry,
    compile_target,
    enum_name,
)
from protocol.config_image import IMAGE_SIZE
from protocol.limits import DEFAULT_BAUD
from sim import EdgeFollower, EvaluationError, LineWorld, Observation, Track, WorldConfig
from sim.evaluation import OFF_LINE_WIDTHS, V1, V2, evaluation_starts

from host.errors import LinkError, UsageError
from host.lab.evaluation import evaluate_controller, evaluation_block, teacher_seconds, time_limit_s, verdicts
from host.lab.presets import DEFAULT, Variant, parse_variant, variant_of_bits
from host.lab.starts import StartRobots, TickCallback, controller_of, is_watched, run_starts, side_by_side, \
    start_jobs, start_seeds
from host.lab.tracks import find_track
from host.runtime import flasher
from host.runtime.firmware_process import STARTED_HERE, firmware_link
from host.runtime.kb_tools import kb_json
from host.runtime.link import Link, LinkStats
from host.runtime.session import KbSnapshot, Session

#: Training stops after this much simulated time even when learning is not complete.
DEFAULT_MAX_TRAIN_S = 300.0
#: ... or after this many laps of progress: the paper's "a lap is enough", with margin.
DEFAULT_MAX_TRAIN_LAPS = 2.0
DEFAULT_TRACK = "oval"
#: The variant ``djsm run``, ``djsm sweep`` and a config file use without one: the
#: recommended preset, whatever it is now (host.lab.presets, docs/results.md).
DEFAULT_VARIANT = DEFAULT
RUN_MODES = ("rl", "teacher")
#: A robot whose centre stays this close to one point is not going anywhere.
STUCK_RADIUS_M = 0.02

@dataclasses.dataclass(frozen=True)
class RunSpec:
    """Everything that decides a run."""

    target: str = "P2"
    seed: int = 1
    track: str = DEFAULT_TRACK
    variant: str = DEFAULT_VARIANT
    mode: str = "rl"
    conflict: str = "specific"
    max_train_s: float = DEFAULT_MAX_TRAIN_S
    #: Also stop training after this many laps of progress (None: no such cap).
    max_train_laps: float | None = DEFAULT_MAX_TRAIN_LAPS
    timeout_ms: int = FirmwareConfig.timeout_ms

    def firmware_config(self) -> FirmwareConfig:
        """The config image this run uploads (UsageError for a bad value)."""
        try:
            compile_target(self.target)
        except TargetExpressionError as exc:
            raise UsageError(str(exc)) from exc
        return FirmwareConfig(
            target=self.target,
            seed=self.seed,
            features=self.variant_set().bits,
            conflict=_choice("conflict policy", self.conflict, ConflictPolicy),
            timeout_ms=self.timeout_ms,
        )

    def variant_set(self) -> Variant:
        """The features of ``variant`` (UsageError naming what is allowed)."""
        return parse_variant(self.variant)

    def load_track(self) -> Track:
        """The track of the run (:func:`~host.lab.tracks.find_track`)."""
        return find_track(self.track)

    def check(self) -> None:
        if self.mode not in RUN_MODES:
            raise UsageError(f"mode {self.mode!r} is not one of {', '.join(RUN_MODES)}")
        if not 0 <= self.seed <= 0xFFFFFFFF:
            raise UsageError(f"seed {self.seed} out of range 0..4294967295")
        config = self.firmware_config()
        config.validate()
        check_teacher_laps(self.load_track(), config, self.track)


def _choice(what: str, name: str, enum: Any) -> int:
    try:
        return enum[name.upper()]
    except KeyError:
        allowed = ", ".join(m.name.lower() for m in enum)
        raise UsageError(f"{what} {name!r} is not one of {allowed}") from None


def move_pwm(config: FirmwareConfig) -> dict[str, tuple[int, int]]:
    return dict(zip("FBLR", config.pwm))


def check_teacher_laps(track: Track, config: FirmwareConfig, source: str) -> None:
    """UsageError for a track the built-in teacher cannot lap with ``config``'s moves.

    DESIGN section 5 refuses such a track before training: the evaluation's time limit
    is a multiple of the teacher's time, so without it nothing can be judged.  The
    answer is cached, so the evaluation that follows does not drive the laps again."""
    try:
        for criteria in (V2, V1):
            teacher_seconds(track, config, criteria)
    except EvaluationError as exc:
        raise UsageError(
            f"track {source} is refused: {exc}; a track must be one the built-in teacher can follow "
            "for 2 laps (a line its sensors see, corners it can turn)"
        ) from exc


def evaluation_limit_s(track: Track, config: FirmwareConfig) -> float:
    """DESIGN section 5: two times the built-in teacher's time for two laps."""
    return time_limit_s(track, config)


def log_meta(spec: RunSpec, where: str, track: Track) -> dict[str, Any]:
    """The meta record of a run's session log (``djsm run --log``, ``djsm sweep
    --log-dir``), so that replay and report read every run's log alike."""
    config = spec.firmware_config()
    return {"spec": dataclasses.asdict(spec), "where": where, "track": track.to_dict(), "baud": DEFAULT_BAUD,
            "control_period_ms": config.control_period_ms,
            # The longest an evaluation start may take: the dashboard's bound of what is left.
            "start_limit_s": round(evaluation_limit_s(track, config), 3),
            # Words print with the variant's memory pairs (SSSSSSSS MM CCCC).
            "memory": list(spec.variant_set().memory),
            # How the firmware reads the sensors: the report reads the states from them.
            "thresholds": {"on": list(config.threshold_on), "off": list(config.threshold_off)}}


# --- where the firmware is -----------------------------------------------------------


# --- the phases ---------------------------------------------------------------------


def _way_along_line(last: Observation, obs: Observation, near_m: float) -> float:
    """Progress from ``last`` to ``obs`` (m), counted only when both are near the line."""
    if last.cross_track_m > near_m or obs.cross_track_m > near_m:
        return 0.0
    return obs.progress_m - last.progress_m


def train(session: Session, spec: RunSpec, on_tick: TickCallback | None = None) -> dict[str, Any]:
    """Train until a whole lap passes without an unknown state (or a new example, for
    the teacher), or until ``max_train_s`` of simulated time or ``max_train_laps``."""
    world, track = session.world, session.track
    config = spec.firmware_config()
    # The teacher reads the sensors as the firmware does: its examples never contradict.
    teacher = EdgeFollower.reading_as_firmware(config.threshold_on, config.threshold_off) \
        if spec.mode == "teacher" else None
    if teacher is None:
        obs = world.reset(seed=spec.seed)
        session.set_mode(Mode.LEARN_RL)
    else:
        # The teacher follows the line; it starts on it, where evaluation starts.
        obs = world.reset(seed=spec.seed, pose=evaluation_starts(track)[0])
        session.set_mode(Mode.LEARN_TEACHER)
    cap_ms = int(spec.max_train_s * 1000)
    met: set[int] = set()  # the line states the teacher met (seen-masks)
    examples_seen = 0
    laps = 0.0
    # Laps count progress made along the line only: off it, the nearest centreline point
    # can jump between two segments in one tick (near an off-line home by metres), and
    # such a jump is no way driven.
    near_m = OFF_LINE_WIDTHS * track.line_width_m
    way = 0.0  # m along the line since the last home: the lap budget
    lap: float | None = 0.0  # m along the line since the last random move: a complete lap
    last = obs
    start_t = obs.t_ms
    complete = False
    # The paper's first failure mode: a rule's action that gets nowhere is never judged
    # (no timeout applies to it), so the robot can sit for minutes against a wall.
    stuck = _StuckUnderRule()
    while obs.t_ms - start_t < cap_ms:
        homes = session.counters.homes
        action = Action[teacher(obs.adc)] if teacher is not None else None
        if teacher is not None:
            met.add(teacher.seen_mask)
        drive = session.tick(obs, action)
        if on_tick:
            on_tick("training", session, obs, drive)
        stuck.update(obs, drive)
        step_m = _way_along_line(last, obs, near_m)
        way += step_m
        if lap is not None:
            lap += step_m
        if session.counters.homes != homes:
            laps += abs(way) / track.length
            way = 0.0
            # The robot is at home now: progress restarts there, so the way to it must
            # not count again from this observation, nor when training ends on this tick.
            obs = world.observation
            lap = None  # measure a complete lap from the next tick
        elif teacher is not None:
            learned = session.counters.examples_pos
            if learned != examples_seen or lap is None:
                examples_seen, lap = learned, 0.0
        elif drive.source == Source.RANDOM or lap is None:
            lap = 0.0
        if lap is not None and abs(lap) >= track.length:
            complete = True
            break
        if spec.max_train_laps is not None and laps + abs(way) / track.length >= spec.max_train_laps:
            break
        last = obs
        obs = world.step(drive.pwm_left, drive.pwm_right)
    laps += abs(way) / track.length
    return {
        "sim_seconds": round((obs.t_ms - start_t) / 1000.0, 3),
        "laps": round(laps, 3),
        "complete": complete,
        "max_train_s": spec.max_train_s,
        "stuck_under_rule_s": round(stuck.longest_ms / 1000.0, 3),
        **({"teacher_states": sorted(met)} if teacher is not None else {}),
    }


class _StuckUnderRule:
    """The longest stretch of training ticks all driven by a rule while the robot's
    centre stays within STUCK_RADIUS_M of where the stretch began."""

    def __init__(self) -> None:
        self.longest_ms = 0
        self._t0: int | None = None
        self._at = (0.0, 0.0)

    def update(self, obs: Observation, drive: Drive) -> None:
        x, y = obs.pose[0], obs.pose[1]
        if drive.source != Source.HYPOTHESIS:
            self._t0 = None
            return
        if self._t0 is None or math.hypot(x - self._at[0], y - self._at[1]) > STUCK_RADIUS_M:
            self._t0, self._at = obs.t_ms, (x, y)
            return
        self.longest_ms = max(self.longest_ms, obs.t_ms - self._t0)


def evaluate_on_one_robot(session: Session, config: FirmwareConfig, seeds: Sequence[int],
                          on_tick: TickCallback | None = None) -> dict[str, Any]:
    """DESIGN section 5 on the one robot of a user's port: the starts one after the other,
    each in work mode, its sensors seeded as on robots of their own."""
    return evaluate_controller(session.world, config, controller_of(session, on_tick),
                               before_start=lambda: session.set_mode(Mode.WORK), seeds=seeds)


def evaluate(session: Session, where: str, flash: str | None, workdir: Path, config: FirmwareConfig, kb: KbSnapshot,
             config_crc: int, seed: int, world_config: WorldConfig, on_tick: TickCallback | None = None,
             attach: Callable[[Link], None] | None = None,
             robots: StartRobots | None = None) -> tuple[dict[str, Any], LinkStats]:
    """The ``evaluation`` block and the counters of the links it used: each start on a
    robot booted from a copy of ``flash`` (:mod:`host.lab.starts`; on ``robots`` when
    they were started ahead) where the firmware is started here, or, on a user's port,
    on that one robot."""
    seeds = start_seeds(seed, session.track)
    if where not in STARTED_HERE or flash is None:
        evaluation, stats = evaluate_on_one_robot(session, config, seeds, on_tick), LinkStats()
    else:
        jobs = start_jobs(where, Path(flash), workdir, session.track, world_config, config, kb, config_crc, seeds,
                          robots)
        starts, stats = run_starts(jobs, on_tick, attach, robots)
        evaluation = evaluation_block(session.track, config, starts)
    return {**evaluation, "start_seeds": seeds}, stats


#: ADC readings of a probe: far on either side of every threshold of the firmware and the teacher.
PROBE_DARK, PROBE_LIGHT = 1000, 20


#: The order the line states are probed in: the lost state (no sensor sees) last.  A
#: robot meets it after it has seen the line, as the teacher did in training; asked
#: first, a variant with a memory pair such as ``sighted`` (HH: seen since the start
#: of the mode) would be asked "lost, the line not seen yet", another state, one the
#: teacher never met.
PROBE_ORDER = (*range(1, 16), 0)


def teacher_match(session: Session, t_ms: int, met: Iterable[int] = ()) -> dict[str, Any]:
    """Ask the trained robot, in work mode, for its move in each of the 16 line states
    (in PROBE_ORDER) and hold it against the built-in teacher's: how many states a rule
    decides, in how many the rule's move is the teacher's, and of the states the teacher
    met in training (``met``, seen-masks) how many the robot answers as the teacher did,
    and which it does not (``differing``, seen-masks)."""
    teacher = EdgeFollower()
    met = set(met)
    session.set_mode(Mode.WORK)
    by_rule = same = 0
    differing = []
    for mask in PROBE_ORDER:
        adc = tuple(PROBE_DARK if mask >> k & 1 else PROBE_LIGHT for k in range(4))
        t_ms += 1000  # a new state each time, a timeout apart: no hold carries over
        drive = session.tick(Observation(t_ms, adc, (0.0, 0.0, 0.0), 0.0, 0.0, (0.0, 0.0)))  # type: ignore[arg-type]
        ruled = drive.source == Source.HYPOTHESIS
        agree = ruled and drive.action == Action[teacher(adc)]  # type: ignore[arg-type]
        by_rule += ruled
        same += agree
        if mask in met and not agree:
            differing.append(mask)
    return {"states": 16, "by_rule": by_rule, "same": same, "met": len(met), "same_met": len(met) - len(differing),
            "differing": sorted(differing)}


def variant_json(variant: Variant) -> dict[str, Any]:
    """A run's ``variant`` (canonical spelling) and ``features`` (sorted names)."""
    return {"variant": variant.canonical, "features": variant.names}


def firmware_json(hello: Hello, status: Telemetry, session: Session) -> dict[str, Any]:
    """The ``firmware`` block of a run's JSON: its memory, config and what it went through."""
    return {
        "ram_used": hello.ram_used,
        "ram_total": hello.ram_total,
        "eeprom_used": hello.eeprom_used,
        "eeprom_total": hello.eeprom_total,
        "config_crc": f"0x{hello.config_crc:08X}",
        "fw_version": hello.fw_version,
        "flash_status": status.flash_status,
        "rx_bad_frames": status.rx_bad_frames,  # damaged frames it dropped, since its last boot
        "reboots": session.counters.reboots,
        "reboot_log": [r.as_json() for r in session.reboots],
    }


def start_robots_ahead(where: str, workdir: Path, track: Track, watched: bool) -> StartRobots | None:
    """The robots of the evaluation's starts, spawned now so that their start-up overlaps
    the run's own (:mod:`host.lab.starts`): for the firmware model as its own process, when
    the starts run side by side; else None (they are booted when their start comes)."""
    if where != "subprocess" or not side_by_side(where, len(evaluation_starts(track)), watched):
        return None
    return StartRobots(workdir, len(evaluation_starts(track)))


def run_experiment(spec: RunSpec, where: str = "subprocess", flash: str | None = None,
                   on_tick: TickCallback | None = None, world_config: WorldConfig = WorldConfig(),
                   attach: Callable[[Link], None] | None = None,
                   before_upload: Callable[[Link], None] | None = None,
                   avr_stats: str | None = None) -> dict[str, Any]:
    """Configure the firmware, train, evaluate; the JSON of DESIGN section 6.

    ``attach`` is called with the link before its first frame, for observers such as
    a log that taps every frame; ``before_upload`` just before the run's config
    replaces the robot's (to read what it replaces); ``avr_stats`` as for
    :func:`firmware_link`.
    """
    spec.check()
    config = spec.firmware_config()
    track = spec.load_track()
    wall0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="djsm-") as tmp, contextlib.ExitStack() as stack:
        # Started here, the trained robot's flash is what each evaluation start boots from.
        flash = flash or (str(Path(tmp) / "robot.flash") if where in STARTED_HERE else None)
        # The starts' robots are spawned first: their imports then overlap the run's own
        # robot's start-up and config upload, not training's lockstep, which they slowed.
        robots = start_robots_ahead(where, Path(tmp), track, is_watched(on_tick, attach))
        if robots is not None:
            stack.enter_context(robots)
        link = stack.enter_context(firmware_link(where, flash, attach, avr_stats))
        if before_upload is not None:
            before_upload(link)
        hello = flasher.upload(link, config)
        link.command(KbClear())
        world = LineWorld(track, world_config)
        session = Session(link, world, track)
        # A firmware that reboots mid-run gets this config checked and this base back.
        session.config_crc = hello.config_crc
        session.follow_kb(KbSnapshot())
        wall_train = time.perf_counter()
        training = train(session, spec, on_tick)
        session.set_mode(Mode.IDLE)
        kb = session.read_kb()
        if where in STARTED_HERE:
            link.command(KbSave())  # what was learned, in the flash the starts boot from
        wall_eval = time.perf_counter()
        evaluation, eval_link = evaluate(session, where, flash, Path(tmp), config, kb, hello.config_crc,
                                         spec.seed, world_config, on_tick, attach, robots)
        match = teacher_match(session, session.world.t_ms, training.get("teacher_states", ())) \
            if spec.mode == "teacher" else None
        wall_end = time.perf_counter()
        session.set_mode(Mode.IDLE)
        status = session.status()
        link.drain()
        link_stats = LinkStats.total((link.stats, eval_link)).as_json()
    c = session.counters
    training.update({
        "examples_pos": len(kb.examples_pos),
        "examples_neg": len(kb.examples_neg),
        "homes": c.homes,
        "unknown_states": status.unknown_states,
        "classified": {str(rule): n for rule, n in sorted(c.rules.items())},
        "table_full": status.table_full,
    })
    return {
        **verdicts(evaluation),
        "target": spec.target,
        "seed": spec.seed,
        **variant_json(spec.variant_set()),
        "track": track.name,
        "mode": spec.mode,
        "conflict": spec.conflict,
        **kb_json(kb, len(spec.variant_set().memory)),
        "training": training,
        "evaluation": evaluation,
        **({"teacher_match": match} if match is not None else {}),
        "link": link_stats,
        "firmware": firmware_json(hello, status, session),
        "timing": {
            "wall_s": round(wall_end - wall0, 3),
            "train_wall_s": round(wall_eval - wall_train, 3),
            "eval_wall_s": round(wall_end - wall_eval, 3),
            "where": where if where in STARTED_HERE else "port",
        },
    }


def evaluate_only(where: str = "subprocess", flash: str | None = None, track_name: str = DEFAULT_TRACK,
                  seed: int = 1, on_tick: TickCallback | None = None, world_config: WorldConfig = WorldConfig(),
                  attach: Callable[[Link], None] | None = None,
                  check: Callable[[Link], None] | None = None) -> dict[str, Any]:
    """DESIGN section 5 on what the robot already knows: its own config, no upload, no learning.

    ``where`` as for :func:`firmware_link`; with ``flash`` the firmware boots from that
    file.  ``seed`` seeds the simulated sensors' noise.  ``check`` sees the link once
    the robot's config is read, before the evaluation, and may refuse it by raising.
    The ``evaluation`` block is the one :func:`run_experiment` writes.
    """
    track = find_track(track_name)
    wall0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="djsm-") as tmp:
        flash = flash or (str(Path(tmp) / "robot.flash") if where in STARTED_HERE else None)
        with firmware_link(where, flash, attach) as link:
            hello = link.ask(HelloReq(), Hello)
            image = flasher.read_image(link, IMAGE_SIZE)
            try:
                config = FirmwareConfig.from_image(image)
            except ConfigImageError as exc:
                raise LinkError(f"the robot's config does not parse: {exc}") from exc
            check_teacher_laps(track, config, track_name)
            if check is not None:
                check(link)
            world = LineWorld(track, world_config)
            session = Session(link, world, track)
            session.config_crc = hello.config_crc
            kb = session.read_kb()
            evaluation, eval_link = evaluate(session, where, flash, Path(tmp),
                                             config, kb, hello.config_crc, seed, world_config, on_tick, attach)
            session.set_mode(Mode.IDLE)
            status = session.status()
            link.drain()
            link_stats = LinkStats.total((link.stats, eval_link)).as_json()
    wall_end = time.perf_counter()
    return {
        **verdicts(evaluation),
        "target": config.target,
        "seed": seed,
        **variant_json(variant_of_bits(config.features)),
        "track": track.name,
        "conflict": enum_name(ConflictPolicy, config.conflict),
        **kb_json(kb, len(variant_of_bits(config.features).memory)),
        "evaluation": evaluation,
        "link": link_stats,
        "firmware": firmware_json(hello, status, session),
        "timing": {
            "wall_s": round(wall_end - wall0, 3),
            "where": where if where in STARTED_HERE else "port",
        },
    }
