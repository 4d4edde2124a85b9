"""What "good" means (DESIGN section 5): starts on the line, the judge of one start, runs.

A start passes when, within the time limit, the robot's projected progress along the
centreline reaches 2 full laps in either direction, and its centre never stays more than
3 line widths from the line for over 2 s.  A controller is `good` when all 4 evenly
spaced starts pass with a limit of 3 times the built-in teacher's time for 2 laps.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from sim.config import WorldConfig
from sim.errors import EvaluationError
from sim.teacher import teacher_controller
from sim.track import Pose, Track
from sim.world import LineWorld, Observation

LAPS_REQUIRED = 2.0
OFF_LINE_WIDTHS = 3.0
OFF_LINE_MAX_S = 2.0
TIME_LIMIT_FACTOR = 3.0
EVALUATION_STARTS = 4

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
    ) -> None:
        if not time_limit_s > 0:
            raise EvaluationError(f"time limit is {time_limit_s!r} s; it must be positive")
        self._length = track.length
        self._limit_ms = time_limit_s * 1000.0
        self._laps_required = laps_required
        self._off_line_m = off_line_widths * track.line_width_m
        self._off_line_max_ms = off_line_max_s * 1000.0
        self._t0_ms: int | None = None
        self._p0_m = 0.0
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
        self.laps = (observation.progress_m - self._p0_m) / self._length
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


def run_start(
    world: LineWorld,
    controller: Controller,
    pose: Pose,
    time_limit_s: float,
    seed: int | None = None,
) -> StartResult:
    """Reset the world to pose, then controller -> step -> judge until the judge decides."""
    judge = StartJudge(world.track, time_limit_s)
    observation = world.reset(seed=seed, pose=pose)
    judge.update(observation)
    while not judge.done:
        pwm_left, pwm_right = controller(observation)
        observation = world.step(pwm_left, pwm_right)
        judge.update(observation)
    return StartResult(
        passed=bool(judge.passed),
        laps=judge.laps,
        sim_seconds=judge.elapsed_ms / 1000.0,
        reason=judge.reason,
    )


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
) -> float:
    """Simulated seconds the built-in teacher needs for 2 laps from the first start.

    The evaluation's time limit is TIME_LIMIT_FACTOR times this.  Raises
    EvaluationError if the teacher itself does not make it (a broken sim or move table).
    """
    world = LineWorld(track, config)
    start = evaluation_starts(track)[0]
    result = run_start(world, teacher_controller(move_pwm), start, _TEACHER_CAP_S, seed=seed)
    if not result.passed:
        raise EvaluationError(
            f"the built-in teacher did not do {LAPS_REQUIRED:g} laps of track {track.name!r} "
            f"({result.reason} after {result.sim_seconds:.1f} s, {result.laps:.2f} laps) "
            f"with move table {dict(move_pwm)}"
        )
    return result.sim_seconds
