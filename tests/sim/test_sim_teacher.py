"""The built-in teacher: its rule table, and DESIGN section 5's sanity check of the sim."""

from __future__ import annotations

import itertools

import pytest

from sim.errors import ConfigError, EvaluationError
from sim.evaluation import TIME_LIMIT_FACTOR, run_evaluation, teacher_two_lap_seconds
from sim.teacher import MOVES, EdgeFollower, sees_line, teacher_controller
from sim.track import BUILTIN_TRACKS, load_track
from sim.world import LineWorld, WorldConfig

# The firmware's default move table; the teacher is tuned for it.
MOVE_PWM = {"F": (150, 150), "B": (-150, -150), "L": (0, 150), "R": (150, 0)}
BLACK, WHITE = 900, 100


def _adc(*seen: int) -> tuple[int, int, int, int]:
    return tuple(BLACK if k in seen else WHITE for k in (1, 2, 3, 4))  # type: ignore[return-value]


@pytest.mark.parametrize(
    ("seen", "move"),
    [
        ((2,), "L"),  # the paper's rule for target P2: sensor 2 sees the line -> left
        ((3,), "R"),
        ((2, 3), "F"),
        ((1,), "L"),
        ((1, 2), "L"),
        ((1, 2, 3), "L"),
        ((4,), "R"),
        ((3, 4), "R"),
        ((2, 3, 4), "R"),
        ((1, 2, 3, 4), "F"),
        ((), "B"),
    ],
)
def test_rule_table(seen: tuple[int, ...], move: str) -> None:
    assert EdgeFollower()(_adc(*seen)) == move


def test_answers_a_move_letter_for_every_sensor_state() -> None:
    teacher = EdgeFollower()
    for bits in itertools.product((WHITE, BLACK), repeat=4):
        assert teacher(bits) in MOVES  # type: ignore[arg-type]


def test_threshold_is_strictly_above() -> None:
    assert sees_line((500, 501, 0, 1023)) == (False, True, False, True)
    assert EdgeFollower(threshold=950)(_adc(2, 3)) == "B"


def test_lost_move_is_configurable_and_checked() -> None:
    assert EdgeFollower(lost="F")(_adc()) == "F"
    with pytest.raises(ConfigError):
        EdgeFollower(lost="X")


def test_bad_move_table_is_refused() -> None:
    with pytest.raises(EvaluationError, match="'B'"):
        teacher_controller({"F": (150, 150), "L": (0, 150), "R": (150, 0)})
    with pytest.raises(EvaluationError, match="'L'"):
        teacher_controller(dict(MOVE_PWM, L=(0.0, 150.0)))  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def two_lap_seconds() -> dict[str, float]:
    return {name: teacher_two_lap_seconds(load_track(name), MOVE_PWM) for name in BUILTIN_TRACKS}


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_teacher_two_laps_take_a_plausible_time(
    name: str, two_lap_seconds: dict[str, float]
) -> None:
    track = load_track(name)
    seconds = two_lap_seconds[name]
    # Never faster than F flat out, and not crawling either.
    top_speed = 0.5 * (150 - 20) / (255 - 20)
    assert 2 * track.length / top_speed < seconds < 2 * track.length / (0.5 * top_speed)
    assert teacher_two_lap_seconds(track, MOVE_PWM) == seconds  # deterministic


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_teacher_is_good_on_every_builtin_track(
    name: str, seed: int, two_lap_seconds: dict[str, float]
) -> None:
    track = load_track(name)
    world = LineWorld(track, WorldConfig(seed=seed))
    limit = TIME_LIMIT_FACTOR * two_lap_seconds[name]
    results = run_evaluation(world, teacher_controller(MOVE_PWM), limit)
    assert len(results) == 4
    for result in results:
        assert result.passed, result
        assert result.laps >= 2.0 and result.reason == "laps"
        # With 3x slack it should not even come close to the limit.
        assert result.sim_seconds < 1.5 * two_lap_seconds[name]


def test_teacher_fails_with_an_impossible_move_table() -> None:
    # Every move straight ahead: the robot leaves the oval at its first curve.
    straight = {move: (150, 150) for move in MOVES}
    with pytest.raises(EvaluationError, match="off_line"):
        teacher_two_lap_seconds(load_track("oval"), straight)
