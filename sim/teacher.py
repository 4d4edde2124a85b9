"""The built-in teacher: a line follower on the four sensor readings, answering move letters.

It is a pure function of which sensors see the line (no memory), like the rules the DJSM
firmware can learn: an example (S, C) from this teacher never contradicts another one
with the same S.  Its moves are the letters F, B, L, R; what PWM a move means is the
firmware's configuration, so it is passed in by whoever drives the world.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from numbers import Integral

from sim.errors import ConfigError, EvaluationError
from sim.sensors import SensorHysteresis
from sim.world import Observation

MOVES: tuple[str, ...] = ("F", "B", "L", "R")


def sees_line(
    adc: tuple[int, int, int, int], threshold: int = 500
) -> tuple[bool, bool, bool, bool]:
    """Which of sensors 1..4 see the line (reading above threshold)."""
    a, b, c, d = adc
    return a > threshold, b > threshold, c > threshold, d > threshold


class EdgeFollower:
    """Follows the line on sensors 2 and 3, steered back by the outer sensors 1 and 4.

    ========================  =====  ==============================================
    sensors that see the line  move   why
    ========================  =====  ==============================================
    1 but not 4                L      the line is far to the left (or turns left)
    4 but not 1                R      the line is far to the right (or turns right)
    2 and 3                    F      centred on the line
    2                          L      drifted right of the line: its left edge is under 2
    3                          R      drifted left of the line
    none                       B      lost (``lost``): back to where the line was seen
    ========================  =====  ==============================================

    Its core is the paper's "ideal" rule set for the target P2 (sensor 2 sees the line:
    turn left, else turn right), i.e. it keeps the line's left edge under sensor 2.

    Backing up when lost is what gets it round 90° corners with pivot turns: the turn
    carries the sensors across the 2 cm tape and off its far side, and reversing brings
    them back onto it, a little more turned each time.  It also means that started off
    the line (the home pose) it backs away; ``lost="F"`` drives towards a line ahead
    instead, at the price of losing sharp corners.
    """

    def __init__(self, threshold: int = 500, lost: str = "B",
                 hysteresis: tuple[Sequence[int], Sequence[int]] | None = None) -> None:
        if lost not in MOVES:
            raise ConfigError(f"lost move is {lost!r}; it must be one of {', '.join(MOVES)}")
        self.threshold = threshold
        self.lost = lost
        #: (threshold_on[4], threshold_off[4]): read the sensors as the firmware does.
        self.hysteresis = (tuple(hysteresis[0]), tuple(hysteresis[1])) if hysteresis is not None else None
        self._reading = SensorHysteresis(*self.hysteresis) if self.hysteresis is not None else None
        self._last_mask = 0

    @classmethod
    def reading_as_firmware(cls, threshold_on: Sequence[int], threshold_off: Sequence[int],
                            lost: str = "B") -> "EdgeFollower":
        """The teacher that sees what the firmware sees: a sensor starts seeing above
        ``threshold_on`` and stops below ``threshold_off``, keeping its state between, so
        its examples (S, C) never contradict each other."""
        return cls(lost=lost, hysteresis=(threshold_on, threshold_off))

    def reset(self) -> None:
        """Nothing seen, as the firmware boots."""
        if self._reading is not None:
            self._reading.reset()

    def sees(self, adc: tuple[int, int, int, int]) -> tuple[bool, bool, bool, bool]:
        """Which of sensors 1..4 see the line, by the plain threshold or the hysteresis."""
        if self._reading is None:
            return sees_line(adc, self.threshold)
        mask = self._reading.update(adc)
        return bool(mask & 1), bool(mask & 2), bool(mask & 4), bool(mask & 8)

    @property
    def seen_mask(self) -> int:
        """The sensors that saw the line at the last call (bit k-1: sensor k)."""
        return self._last_mask

    def __call__(self, adc: tuple[int, int, int, int]) -> str:
        s1, s2, s3, s4 = self.sees(adc)
        self._last_mask = s1 | s2 << 1 | s3 << 2 | s4 << 3
        if s1 and not s4:
            return "L"
        if s4 and not s1:
            return "R"
        if s2 and s3:
            return "F"
        if s2:
            return "L"
        if s3:
            return "R"
        return self.lost


def check_move_pwm(move_pwm: Mapping[str, tuple[int, int]]) -> None:
    """A move table must give a (pwm_left, pwm_right) pair of ints for every move."""
    for move in MOVES:
        pair = move_pwm.get(move)
        if (
            not isinstance(pair, (tuple, list))
            or len(pair) != 2
            or not all(isinstance(v, Integral) and not isinstance(v, bool) for v in pair)
        ):
            raise EvaluationError(
                f"move table entry {move!r} is {pair!r}; every move of {', '.join(MOVES)} "
                "needs a (pwm_left, pwm_right) pair of ints"
            )


def teacher_controller(
    move_pwm: Mapping[str, tuple[int, int]],
    teacher: Callable[[tuple[int, int, int, int]], str] | None = None,
) -> Callable[[Observation], tuple[int, int]]:
    """A controller for ``run_start``: the teacher's move on the readings, as PWM."""
    check_move_pwm(move_pwm)
    policy = EdgeFollower() if teacher is None else teacher
    table = {move: (int(move_pwm[move][0]), int(move_pwm[move][1])) for move in MOVES}

    def control(observation: Observation) -> tuple[int, int]:
        return table[policy(observation.adc)]

    return control
