"""DESIGN section 5 on any controller: the four starts judged both ways, the one JSON.

Both the DJSM firmware (through a session) and the Q-learning policy are judged here,
so their figures mean the same.  Each start is driven once and watched by two judges:
the verdict of section 5 as it stands (:data:`sim.evaluation.V2`) and the earlier one
(:data:`sim.evaluation.V1`, reported as ``result_v1``).  The third condition of
section 5, that the knowledge base drives, is counted here from what the controller
says of each tick: a tick counts for the knowledge base when its action came from what
was learned (DRIVE source ``hypothesis``), against it when it came from a random draw
or from fixed behaviour that is not in the knowledge base (a reflex, a scripted way).
"""

from __future__ import annotations

import functools
import statistics
from collections.abc import Callable, Sequence
from typing import Any

from protocol import FirmwareConfig
from sim import LineWorld, Observation, Track
from sim.track import Pose
from sim.evaluation import (V1, V2, Criteria, JudgedStart, StartJudge, evaluation_starts, result_of,
                            teacher_two_lap_seconds)

#: A start passes condition 3 when at least this share of its ticks the knowledge base drove.
RULE_SHARE_MIN = 0.95

#: The reason of a start that made its laps, but not by the knowledge base.
REASON_RULE_SHARE = "rule_share"

#: One control tick: the PWM to drive, and whether what was learned chose the action.
JudgedController = Callable[[Observation], tuple[int, int, bool]]


@functools.lru_cache(maxsize=64)
def _teacher_seconds(track: Track, pwm: tuple[tuple[int, int], ...], criteria: Criteria,
                     hysteresis: tuple[tuple[int, ...], tuple[int, ...]] | None) -> float:
    return teacher_two_lap_seconds(track, dict(zip("FBLR", pwm)), criteria=criteria, hysteresis=hysteresis)


def teacher_seconds(track: Track, config: FirmwareConfig, criteria: Criteria = V2) -> float:
    """The built-in teacher's simulated time for 2 laps with the config's moves, progress
    counted as ``criteria`` does.  Under V2 the teacher reads the sensors with the
    firmware's thresholds and hysteresis (DESIGN section 5); V1 keeps the reading of the
    earlier definition (one threshold of 500), so that ``result_v1`` stays comparable."""
    hysteresis = (tuple(config.threshold_on), tuple(config.threshold_off)) if criteria is V2 else None
    return _teacher_seconds(track, tuple(config.pwm), criteria, hysteresis)


def time_limit_s(track: Track, config: FirmwareConfig, criteria: Criteria = V2) -> float:
    """A start's time limit: ``criteria.time_limit_factor`` times the teacher's 2 laps."""
    return criteria.time_limit_factor * teacher_seconds(track, config, criteria)


class StartInProgress:
    """One start of DESIGN section 5 under both definitions, driven a tick at a time
    (:class:`sim.evaluation.JudgedStart` with the judges of V2 and V1), the ticks the
    knowledge base drove counted, so that one host can drive several starts in step
    (host.lab.starts).

    Made, the world is at the start pose (``seed`` reseeds its sensor noise; None: the
    stream goes on); while not ``done``, the caller asks its controller for
    ``observation`` and hands the answer to :meth:`advance`; then :meth:`result`."""

    def __init__(self, world: LineWorld, config: FirmwareConfig, pose: Pose, seed: int | None = None) -> None:
        track = world.track
        limit, limit_v1 = time_limit_s(track, config, V2), time_limit_s(track, config, V1)
        self.limit = limit
        self.judge = StartJudge(track, limit, on_line_progress=V2.on_line_progress)
        self.judge_v1 = StartJudge(track, limit_v1, on_line_progress=V1.on_line_progress)
        self.start = JudgedStart(world, pose, (self.judge, self.judge_v1), seed)
        self.ticks = 0  # ticks of the start under V2
        self.learned = 0  # ... of them the knowledge base drove

    @property
    def done(self) -> bool:
        return self.start.done

    @property
    def observation(self) -> Observation:
        return self.start.observation

    def advance(self, left: int, right: int, learned: bool) -> None:
        """The controller's answer to ``observation``: one step of the world, judged."""
        if not self.judge.done:
            self.ticks += 1
            self.learned += learned
        self.start.step(left, right)

    def result(self) -> dict[str, Any]:
        """The start's JSON."""
        now, before = result_of(self.judge), result_of(self.judge_v1)
        share = self.learned / self.ticks if self.ticks else 0.0
        limit = self.limit
        driven = share >= RULE_SHARE_MIN
        return {
            "passed": now.passed and driven,
            "laps": round(now.laps, 3),
            "sim_seconds": round(now.sim_seconds, 3),
            # A start that made its laps by what is not knowledge fails by that.
            "reason": REASON_RULE_SHARE if now.passed and not driven else now.reason,
            "rule_share": round(share, 4),
            "two_laps_s": round(now.sim_seconds if now.passed else limit, 3),
            "v1": {"passed": before.passed, "laps": round(before.laps, 3),
                   "sim_seconds": round(before.sim_seconds, 3), "reason": before.reason},
        }


def judge_one(world: LineWorld, config: FirmwareConfig, controller: JudgedController, pose: Pose,
              seed: int | None = None) -> dict[str, Any]:
    """One start of DESIGN section 5 from ``pose`` under both definitions: its JSON.

    ``seed`` reseeds the world's sensor noise first (None: the stream goes on)."""
    start = StartInProgress(world, config, pose, seed)
    while not start.done:
        start.advance(*controller(start.observation))
    return start.result()


def evaluation_block(track: Track, config: FirmwareConfig, starts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The ``evaluation`` block of a run from its starts' JSON, in the order of the poses."""
    teacher = teacher_seconds(track, config, V2)
    return {
        "starts_passed": sum(s["passed"] for s in starts),
        "laps": round(sum(abs(s["laps"]) for s in starts), 3),
        "time_limit_s": round(time_limit_s(track, config, V2), 3),
        "rule_share": min(s["rule_share"] for s in starts),
        "lap_time_ratio": round(statistics.median(s["two_laps_s"] for s in starts) / teacher, 3),
        "teacher_two_laps_s": round(teacher, 3),
        "starts_passed_v1": sum(s["v1"]["passed"] for s in starts),
        "time_limit_v1_s": round(time_limit_s(track, config, V1), 3),
        "starts": list(starts),
    }


def evaluate_controller(world: LineWorld, config: FirmwareConfig, controller: JudgedController,
                        before_start: Callable[[], None] | None = None,
                        seeds: Sequence[int | None] | None = None) -> dict[str, Any]:
    """Every start on one world, one after the other: the ``evaluation`` block.

    ``config`` gives the move table (F, B, L, R) and the thresholds the teacher's
    reference time is measured with; ``before_start`` is called before each start;
    ``seeds`` reseed the sensor noise per start (None: it goes on from start to start).
    """
    poses = evaluation_starts(world.track)
    starts = []
    for pose, seed in zip(poses, seeds or [None] * len(poses), strict=True):
        if before_start is not None:
            before_start()
        starts.append(judge_one(world, config, controller, pose, seed))
    return evaluation_block(world.track, config, starts)


def verdicts(evaluation: dict[str, Any]) -> dict[str, str]:
    """``result`` (DESIGN section 5) and ``result_v1`` of an evaluation block."""
    n = len(evaluation["starts"])
    return {"result": "good" if evaluation["starts_passed"] == n else "bad",
            "result_v1": "good" if evaluation["starts_passed_v1"] == n else "bad"}
