"""What "good" means (DESIGN section 5): starts on the line, the judge of one start, runs.

A start passes when, within the time limit (2 times the built-in teacher's time for 2
laps), the robot's progress along the centreline reaches 2 full laps in either direction,
counting only progress made between two observations within 3 line widths of the line
(a cut across the field is no progress), and its centre never stays more than 3 line
widths from the line for over 2 s.  A controller is `good` when all 4 evenly spaced
starts pass.  The third condition of section 5, that the knowledge base drives, is the
host's: the simulator knows no firmware.

The earlier definition (:data:`V1`: 3 times the teacher's time, projected progress
counted anywhere) is kept so that earlier figures stay comparable.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from sim.config import WorldConfig
from sim.errors import EvaluationError
from sim.teacher import EdgeFollower, teacher_controller
from sim.track import Pose, Track
from sim.world import LineWorld, Observation

LAPS_REQUIRED = 2.0
OFF_LINE_WIDTHS = 3.0
OFF_LINE_MAX_S = 2.0
EVALUATION_STARTS = 4


@dataclass(frozen=True)
class Criteria:
    """One definition of a passed start: its time limit and how progress counts."""

    #: The time limit is this many times the teacher's time for 2 laps.
    time_limit_factor: float
    #: Progress counts only between two observations within OFF_LINE_WIDTHS of the line.
    on_line_progress: bool


#: DESIGN section 5 as it stands.
V2 = Criteria(time_limit_factor=2.0, on_line_progress=True)
#: The definition before it (``result_v1``): 3 times the teacher, progress counted anywhere.
V1 = Criteria(time_limit_factor=3.0, on_line_progress=False)
TIME_LIMIT_FACTOR = V2.time_limit_factor

# Values of StartJudge.reason / StartResult.reason.
REASON_RUNNING = ""
REASON_LAPS = "laps"
REASON_OFF_LINE = "off_line"
REASON_TIME = "time_limit"

# The teacher's own 2 laps get this much simulated time before it counts as broken.
_TEACHER_CAP_S = 600.0

Controller = Callable[[Observation], tuple[int, int]]


def evaluation_starts(track: Track, n: int = EVALUATION_STARTS) -> list[Pose]:
    """n poses on the centreline at s = k * length / n, heading along increasing s."""
    if n < 1:
        raise EvaluationError(f"number of evaluation starts is {n}; it must be at least 1")
    return [track.pose_at(k * track.length / n) for k in range(n)]


class StartJudge:
    """Watches the observations of one start and decides it (see the module docstring).

    Laps and time count from the first observation it is given, which must come after
    the reset/teleport to the start pose (progress is measured from there).
    """

    def __init__(
        self,
        track: Track,
        time_limit_s: float,
        laps_required: float = LAPS_REQUIRED,
        off_line_widths: float = OFF_LINE_WIDTHS,
        off_line_max_s: float = OFF_LINE_MAX_S,
        on_line_progress: bool = V2.on_line_progress,
    ) -> None:
        if not time_limit_s > 0:
            raise EvaluationError(f"time limit is {time_limit_s!r} s; it must be positive")
        self._length = track.length
        self._limit_ms = time_limit_s * 1000.0
        self._laps_required = laps_required
        self._off_line_m = off_line_widths * track.line_width_m
        self._off_line_max_ms = off_line_max_s * 1000.0
        self._on_line_progress = on_line_progress
        self._t0_ms: int | None = None
        self._p0_m = 0.0
        self._last: Observation | None = None
        self._way_m = 0.0
        self._off_since_ms: int | None = None
        self.elapsed_ms = 0
        self.laps = 0.0
        self.passed: bool | None = None
        self.reason = REASON_RUNNING

    @property
    def done(self) -> bool:
        return self.passed is not None

    def update(self, observation: Observation) -> None:
        if self.done:
            return
        t_ms = observation.t_ms
        if self._t0_ms is None:
            self._t0_ms = t_ms
            self._p0_m = observation.progress_m
        self.elapsed_ms = t_ms - self._t0_ms
        if not self._on_line_progress:
            self.laps = (observation.progress_m - self._p0_m) / self._length
        else:
            last, self._last = self._last, observation
            if (last is not None and last.cross_track_m <= self._off_line_m
                    and observation.cross_track_m <= self._off_line_m):
                self._way_m += observation.progress_m - last.progress_m
            self.laps = self._way_m / self._length
        if observation.cross_track_m > self._off_line_m:
            if self._off_since_ms is None:
                self._off_since_ms = t_ms
            elif t_ms - self._off_since_ms > self._off_line_max_ms:
                self._decide(False, REASON_OFF_LINE)
                return
        else:
            self._off_since_ms = None
        if abs(self.laps) >= self._laps_required:
            self._decide(True, REASON_LAPS)
        elif self.elapsed_ms >= self._limit_ms:
            self._decide(False, REASON_TIME)

    def _decide(self, passed: bool, reason: str) -> None:
        self.passed = passed
        self.reason = reason


@dataclass(frozen=True)
class StartResult:
    passed: bool
    laps: float
    sim_seconds: float
    reason: str


class JudgedStart:
    """One start driven a tick at a time and watched by ``judges`` (several definitions
    judge the one same drive): made, the world is at ``pose`` (``seed`` reseeds its
    sensor noise; None: the stream goes on); while not ``done`` the caller gets its
    controller's PWM for ``observation`` and hands it to :meth:`step`.  The loop is the
    caller's, so that one caller can drive several starts in step."""

    def __init__(self, world: LineWorld, pose: Pose, judges: Sequence[StartJudge], seed: int | None = None) -> None:
        self.world = world
        self.judges = tuple(judges)
        self.observation = world.reset(seed=seed, pose=pose)
        for judge in self.judges:
            judge.update(self.observation)

    @property
    def done(self) -> bool:
        return all(judge.done for judge in self.judges)

    def step(self, pwm_left: int, pwm_right: int) -> None:
        self.observation = self.world.step(pwm_left, pwm_right)
        for judge in self.judges:
            judge.update(self.observation)


def judge_start(
    world: LineWorld,
    controller: Controller,
    pose: Pose,
    judges: Sequence[StartJudge],
    seed: int | None = None,
) -> None:
    """Reset the world to pose, then controller -> step -> judges until every judge has
    decided: several definitions judge the one same drive."""
    start = JudgedStart(world, pose, judges, seed)
    while not start.done:
        start.step(*controller(start.observation))


def result_of(judge: StartJudge) -> StartResult:
    return StartResult(
        passed=bool(judge.passed),
        laps=judge.laps,
        sim_seconds=judge.elapsed_ms / 1000.0,
        reason=judge.reason,
    )


def run_start(
    world: LineWorld,
    controller: Controller,
    pose: Pose,
    time_limit_s: float,
    seed: int | None = None,
    criteria: Criteria = V2,
) -> StartResult:
    """Reset the world to pose, then controller -> step -> judge until the judge decides."""
    judge = StartJudge(world.track, time_limit_s, on_line_progress=criteria.on_line_progress)
    judge_start(world, controller, pose, (judge,), seed)
    return result_of(judge)


def run_evaluation(
    world: LineWorld,
    controller: Controller,
    time_limit_s: float,
    n: int = EVALUATION_STARTS,
) -> list[StartResult]:
    """run_start from each of the evaluation starts in turn; `good` = all of them pass."""
    return [
        run_start(world, controller, pose, time_limit_s)
        for pose in evaluation_starts(world.track, n)
    ]


def teacher_two_lap_seconds(
    track: Track,
    move_pwm: Mapping[str, tuple[int, int]],
    config: WorldConfig = WorldConfig(),
    seed: int = 0,
    criteria: Criteria = V2,
    hysteresis: tuple[Sequence[int], Sequence[int]] | None = None,
) -> float:
    """Simulated seconds the built-in teacher needs for 2 laps from the first start,
    progress counted as ``criteria`` counts it; with ``hysteresis`` (the firmware's
    thresholds on and off) the teacher reads the sensors as the firmware does.

    The evaluation's time limit is ``criteria.time_limit_factor`` times this.  Raises
    EvaluationError if the teacher itself does not make it (a broken sim or move table).
    """
    world = LineWorld(track, config)
    start = evaluation_starts(track)[0]
    teacher = EdgeFollower(hysteresis=hysteresis) if hysteresis is not None else None
    result = run_start(world, teacher_controller(move_pwm, teacher), start, _TEACHER_CAP_S, seed=seed,
                       criteria=criteria)
    if not result.passed:
        raise EvaluationError(
            f"the built-in teacher did not do {LAPS_REQUIRED:g} laps of track {track.name!r} "
            f"({result.reason} after {result.sim_seconds:.1f} s, {result.laps:.2f} laps) "
            f"with move table {dict(move_pwm)}"
        )
    return result.sim_seconds
