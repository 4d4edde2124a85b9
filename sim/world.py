"""The simulated world: one robot on one track, stepped one control period at a time.

Gymnasium-like: ``reset()`` gives the first observation, ``step(pwm_left, pwm_right)``
advances exactly one control period and gives the next.  Deterministic: the same seed and
the same sequence of calls give bit-identical observations.
"""

from __future__ import annotations

import math
from numbers import Integral
from typing import NamedTuple

from sim.config import WorldConfig
from sim.errors import ConfigError, DriveError, PoseError
from sim.motor import PWM_MAX, WheelMotors
from sim.physics import RobotPhysics
from sim.progress import ProgressTracker
from sim.sensors import LineSensorArray
from sim.track import Pose, Track

__all__ = ["LineWorld", "Observation", "WorldConfig"]

# The wheels count as slipping (robot stuck) when they turn at least this fast...
_STUCK_MIN_SPEED_MPS = 0.02
# ...and the ground moves under them at less than this share of their speed.
_STUCK_SPEED_RATIO = 0.5


class Observation(NamedTuple):
    """What the world looks like after a reset, teleport or step (see LineWorld).

    A named tuple: one is made every simulated step, and a tuple is made in a quarter
    of the time of a frozen dataclass; it is read-only all the same.
    """

    t_ms: int
    adc: tuple[int, int, int, int]
    pose: tuple[float, float, float]
    progress_m: float
    cross_track_m: float
    wheel_speeds_mps: tuple[float, float]
    stuck: bool = False


class LineWorld:
    """A differential-drive robot with four line sensors on a track, in pymunk.

    Observation (returned by ``reset``, ``teleport`` and ``step``):

    ====================  ========================  ============================================
    field                 unit / range              meaning
    ====================  ========================  ============================================
    ``t_ms``              int ms, 0 at reset        simulated time; keeps running over teleport
    ``adc``               4 x int, 0..1023          line sensors 1..4 (1 = leftmost), higher =
                                                    darker: about ``adc_white`` on the floor,
                                                    ``adc_black`` fully over the line, + noise
    ``pose``              m, m, rad in [-pi, pi)    axle centre x, y; heading (0 = +x, CCW +)
    ``progress_m``        m, signed                 unwrapped progress of the axle centre's
                                                    projection on the centreline since reset /
                                                    teleport; + = direction of increasing s
    ``cross_track_m``     m, >= 0                   distance of the axle centre from the line
    ``wheel_speeds_mps``  m/s, m/s                  ground speed of the left / right wheel
                                                    along the heading (+ = forward)
    ``stuck``             bool                      the wheels turn but slip: robot blocked
    ====================  ========================  ============================================

    Action (``step(pwm_left, pwm_right)``):

    ====================  ========================  ============================================
    argument              unit / range              meaning
    ====================  ========================  ============================================
    ``pwm_left``          int, -255..255            left motor PWM, + = forward; out of range
                                                    is clamped; below ``pwm_dead_band`` = still
    ``pwm_right``         int, -255..255            right motor PWM, as the left
    ====================  ========================  ============================================

    Steady tyre speed is linear from 0 at the dead band to ``max_wheel_speed_mps`` at 255;
    each wheel approaches it with time constant ``motor_tau_s``.  The PWM holds for the
    whole control period ``dt_s`` (``substeps`` physics steps).
    """

    def __init__(self, track: Track, config: WorldConfig = WorldConfig()) -> None:
        self._track = track
        self._config = config
        self._motors = WheelMotors(
            config.max_wheel_speed_mps, config.pwm_dead_band, config.motor_tau_s, config.substep_s
        )
        self._sensors = LineSensorArray(
            track,
            config.sensor_forward_m,
            config.sensor_lateral_m,
            config.sensor_radius_m,
            config.sensor_raster_m,
            config.adc_white,
            config.adc_black,
            config.adc_noise,
        )
        self._progress = ProgressTracker(track)
        self._physics = RobotPhysics(track.field, config, track.home)
        self._steps = 0
        self._step_ms = config.dt_s * 1000.0
        self._observation = self.reset(seed=config.seed)

    @property
    def track(self) -> Track:
        return self._track

    @property
    def config(self) -> WorldConfig:
        return self._config

    @property
    def t_ms(self) -> int:
        """Simulated time in whole milliseconds since the last reset."""
        return round(self._steps * self._step_ms)

    @property
    def pose(self) -> Pose:
        """(x, y, heading_rad) of the axle centre."""
        return self._physics.pose

    @property
    def observation(self) -> Observation:
        """The observation last returned (by reset, teleport or step)."""
        return self._observation

    def reset(self, seed: int | None = None, pose: Pose | None = None) -> Observation:
        """Time back to 0, robot at rest at pose (default: the track's home pose).

        With ``seed`` the sensor noise restarts from that seed; without it the noise
        sequence carries on.
        """
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, Integral) or seed < 0:
                raise ConfigError(f"reset seed is {seed!r}; it must be a non-negative int")
            self._sensors.reseed(int(seed))
        self._steps = 0
        return self._place(self._track.home if pose is None else pose)

    def teleport(self, pose: Pose) -> Observation:
        """Pick the robot up and put it down at rest at pose; time keeps running."""
        return self._place(pose)

    def step(self, pwm_left: int, pwm_right: int) -> Observation:
        """Drive both motors with these PWM values for one control period."""
        self._motors.command(
            _checked_pwm(pwm_left, "pwm_left"), _checked_pwm(pwm_right, "pwm_right")
        )
        physics = self._physics
        motors = self._motors
        substep_s = self._config.substep_s
        for _ in range(self._config.substeps):
            left, right = motors.advance()
            physics.drive(left, right)
            physics.step(substep_s)
        self._steps += 1
        return self._observe()

    def _place(self, pose: Pose) -> Observation:
        x, y, theta = self._checked_pose(pose)
        self._physics.place(x, y, theta)
        self._motors.stop()
        self._progress.restart()
        return self._observe()

    def _checked_pose(self, pose: Pose) -> Pose:
        try:
            x, y, theta = (float(v) for v in pose)
        except (TypeError, ValueError) as exc:
            raise PoseError(f"pose {pose!r} is not (x, y, theta_rad)") from exc
        if not all(math.isfinite(v) for v in (x, y, theta)):
            raise PoseError(f"pose {pose!r} has a non-finite value")
        return x, y, theta

    def _observe(self) -> Observation:
        x, y, theta, ground_left, ground_right = self._physics.state()
        self._progress.update(x, y)
        motors = self._motors
        driven = max(abs(motors.left_mps), abs(motors.right_mps))
        slip = max(abs(motors.left_mps - ground_left), abs(motors.right_mps - ground_right))
        observation = Observation(
            t_ms=self.t_ms,
            adc=self._sensors.read(x, y, theta),
            pose=(x, y, theta),
            progress_m=self._progress.progress_m,
            cross_track_m=self._progress.cross_track_m,
            wheel_speeds_mps=(ground_left, ground_right),
            stuck=driven >= _STUCK_MIN_SPEED_MPS and slip > _STUCK_SPEED_RATIO * driven,
        )
        self._observation = observation
        return observation


def _checked_pwm(value: int, name: str) -> int:
    # numpy integers are accepted (arrays of PWM are common); bools and floats are not,
    # a float PWM is a unit mistake somewhere upstream.  Plain int first: the ABC check is
    # slow and this runs twice per step.
    if type(value) is int:
        return -PWM_MAX if value < -PWM_MAX else PWM_MAX if value > PWM_MAX else value
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise DriveError(f"{name} is {value!r}; it must be an int in -{PWM_MAX}..{PWM_MAX}")
    return max(-PWM_MAX, min(PWM_MAX, int(value)))
