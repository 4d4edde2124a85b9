"""Evaluation (DESIGN section 5): the starts, the judge of one start, run_start."""

from __future__ import annotations

import math

import pytest

from sim.errors import EvaluationError
from sim.evaluation import (
    REASON_LAPS,
    REASON_OFF_LINE,
    REASON_RUNNING,
    REASON_TIME,
    StartJudge,
    evaluation_starts,
    run_start,
)
from sim.teacher import teacher_controller
from sim.track import BUILTIN_TRACKS, Track, load_track
from sim.world import LineWorld, Observation

MOVE_PWM = {"F": (150, 150), "B": (-150, -150), "L": (0, 150), "R": (150, 0)}


def _obs(t_ms: int, progress_m: float = 0.0, cross_track_m: float = 0.0) -> Observation:
    return Observation(t_ms, (0, 0, 0, 0), (0.0, 0.0, 0.0), progress_m, cross_track_m, (0.0, 0.0))


@pytest.fixture(scope="module")
def oval() -> Track:
    return load_track("oval")


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_starts_are_on_the_line_evenly_spaced(name: str) -> None:
    track = load_track(name)
    starts = evaluation_starts(track)
    assert len(starts) == 4
    for k, (x, y, heading) in enumerate(starts):
        s, distance, _ = track.project(x, y)
        assert distance == pytest.approx(0.0, abs=1e-9)
        assert s == pytest.approx(k * track.length / 4, abs=1e-9)
        assert (x, y, heading) == track.pose_at(k * track.length / 4)
    assert len(evaluation_starts(track, 6)) == 6
    with pytest.raises(EvaluationError):
        evaluation_starts(track, 0)


def test_judge_passes_at_two_laps_either_way(oval: Track) -> None:
    for sign in (1.0, -1.0):
        judge = StartJudge(oval, time_limit_s=100.0)
        judge.update(_obs(0))
        judge.update(_obs(10_000, sign * 1.99 * oval.length))
        assert not judge.done and judge.passed is None and judge.reason == REASON_RUNNING
        judge.update(_obs(10_010, sign * 2.0 * oval.length))
        assert judge.done and judge.passed and judge.reason == REASON_LAPS
        assert judge.laps == pytest.approx(sign * 2.0)


def test_judge_counts_from_its_first_observation(oval: Track) -> None:
    judge = StartJudge(oval, time_limit_s=10.0)
    judge.update(_obs(5_000, 1.5 * oval.length))
    judge.update(_obs(14_000, 3.0 * oval.length))
    assert not judge.done and judge.laps == pytest.approx(1.5) and judge.elapsed_ms == 9_000
    judge.update(_obs(15_000, 3.0 * oval.length))
    assert judge.done and not judge.passed and judge.reason == REASON_TIME


def test_judge_allows_up_to_two_seconds_off_the_line(oval: Track) -> None:
    far = 3.0 * oval.line_width_m + 0.001
    judge = StartJudge(oval, time_limit_s=100.0)
    judge.update(_obs(0))
    for t in range(1_000, 3_001, 10):  # off for exactly 2 s: allowed
        judge.update(_obs(t, 0.0, far))
    judge.update(_obs(3_010, 0.0, 0.0))  # back on the line resets the clock
    for t in range(3_020, 5_021, 10):
        judge.update(_obs(t, 0.0, far))
    assert not judge.done
    judge.update(_obs(5_030, 0.0, far))  # now 2.01 s off
    assert judge.done and not judge.passed and judge.reason == REASON_OFF_LINE
    judge.update(_obs(5_040, 5.0 * oval.length))  # decided: later updates change nothing
    assert judge.passed is False and judge.reason == REASON_OFF_LINE


def test_exactly_three_widths_is_still_on_the_line(oval: Track) -> None:
    judge = StartJudge(oval, time_limit_s=100.0)
    for t in range(0, 5_000, 10):
        judge.update(_obs(t, 0.0, 3.0 * oval.line_width_m))
    assert not judge.done


def test_judge_rejects_a_bad_limit(oval: Track) -> None:
    with pytest.raises(EvaluationError):
        StartJudge(oval, time_limit_s=0.0)


def test_driving_straight_off_the_line_fails_after_two_seconds(oval: Track) -> None:
    world = LineWorld(oval)
    x, y, heading = evaluation_starts(oval)[0]
    outwards = (x, y, heading - math.pi / 2)  # bottom straight, facing the wall below it
    result = run_start(world, lambda _: (150, 150), outwards, time_limit_s=60.0)
    assert not result.passed and result.reason == REASON_OFF_LINE
    # Leaving 6 cm takes about 0.27 s at this speed; then 2 s more.
    assert 2.0 < result.sim_seconds < 2.6
    assert abs(result.laps) < 0.05


def test_driving_along_the_line_passes(oval: Track) -> None:
    world = LineWorld(oval)
    result = run_start(
        world, teacher_controller(MOVE_PWM), evaluation_starts(oval)[2], time_limit_s=60.0
    )
    assert result.passed and result.reason == REASON_LAPS
    assert result.laps >= 2.0 and 20.0 < result.sim_seconds < 60.0


def test_standing_still_on_the_line_times_out(oval: Track) -> None:
    world = LineWorld(oval)
    result = run_start(world, lambda _: (0, 0), evaluation_starts(oval)[1], time_limit_s=3.0)
    assert not result.passed and result.reason == REASON_TIME
    assert result.sim_seconds == pytest.approx(3.0)
    assert result.laps == 0.0


def test_run_start_is_reproducible_with_a_seed(oval: Track) -> None:
    world = LineWorld(oval)
    controller = teacher_controller(MOVE_PWM)
    first = run_start(world, controller, evaluation_starts(oval)[3], 60.0, seed=4)
    second = run_start(world, controller, evaluation_starts(oval)[3], 60.0, seed=4)
    assert first == second
