"""The drive motors: PWM to tyre speed, with a dead band and a first-order lag.

A small DC gear motor does not turn below some PWM (static friction) and then speeds up
roughly linearly to its no-load speed at full PWM; it reaches a new speed with a time
constant set by rotor inertia.  Speeds are tyre surface speeds in m/s, what the
differential drive needs.
"""

from __future__ import annotations

import math

PWM_MAX = 255


def pwm_to_speed(pwm: int, max_speed_mps: float, dead_band: int) -> float:
    """Steady tyre speed (m/s, signed) for a PWM value in -255..255.

    Zero inside the dead band, then linear from 0 at the band's edge to max_speed_mps at
    |PWM| = 255, so the map has no jump where the motor starts turning.
    """
    magnitude = abs(pwm)
    if magnitude < dead_band:
        return 0.0
    speed = max_speed_mps * (magnitude - dead_band) / (PWM_MAX - dead_band)
    return speed if pwm > 0 else -speed


class WheelMotors:
    """The two wheel motors' speeds, each lagging towards its PWM's steady speed."""

    def __init__(
        self, max_speed_mps: float, dead_band: int, tau_s: float, substep_s: float
    ) -> None:
        self._max_speed = max_speed_mps
        self._dead_band = dead_band
        # Exact discretisation of dv/dt = (target - v) / tau over one physics substep.
        self._alpha = 1.0 - math.exp(-substep_s / tau_s)
        self.left_mps = 0.0
        self.right_mps = 0.0
        self._target_left = 0.0
        self._target_right = 0.0

    def command(self, pwm_left: int, pwm_right: int) -> None:
        """Set both PWM values; they hold until the next command."""
        self._target_left = pwm_to_speed(pwm_left, self._max_speed, self._dead_band)
        self._target_right = pwm_to_speed(pwm_right, self._max_speed, self._dead_band)

    def advance(self) -> tuple[float, float]:
        """Move both speeds one substep towards their targets; returns (left, right) m/s."""
        self.left_mps += (self._target_left - self.left_mps) * self._alpha
        self.right_mps += (self._target_right - self.right_mps) * self._alpha
        return self.left_mps, self.right_mps

    def stop(self) -> None:
        """Motors at rest with zero PWM (a robot just picked up and put down)."""
        self.left_mps = self.right_mps = 0.0
        self._target_left = self._target_right = 0.0
