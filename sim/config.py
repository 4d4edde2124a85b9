"""The robot and world parameters: one frozen value, checked on construction.

Defaults describe a small two-wheel line robot (about 12 x 10 cm, 0.3 kg, 0.5 m/s top
speed) with four reflectance sensors 7 cm ahead of the wheel axle, run at 100 Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.errors import ConfigError

# How each float setting is checked: "positive", "non-negative" or just "finite".
_NUMBER_RULES = {
    "dt_s": "positive",
    "wheel_base_m": "positive",
    "wheel_radius_m": "positive",
    "max_wheel_speed_mps": "positive",
    "motor_tau_s": "positive",
    "chassis_mass_kg": "positive",
    "chassis_length_m": "positive",
    "chassis_width_m": "positive",
    "chassis_forward_m": "finite",
    "grip_force_n": "positive",
    "grip_torque_nm": "positive",
    "wall_friction": "non-negative",
    "sensor_forward_m": "finite",
    "sensor_radius_m": "positive",
    "sensor_raster_m": "positive",
    "adc_noise": "non-negative",
}


@dataclass(frozen=True)
class WorldConfig:
    """Everything physical about the robot and the simulation step.

    Lengths in metres, times in seconds, robot frame: +x forward, +y left, origin at the
    middle of the wheel axle (the point the pose refers to).
    """

    dt_s: float = 0.01
    """One control period: the time a ``step()`` advances (100 Hz)."""
    substeps: int = 2
    """Physics steps per control period."""
    wheel_base_m: float = 0.10
    """Distance between the two driven wheels' contact points."""
    wheel_radius_m: float = 0.021
    """Descriptive only: speeds are modelled at the tyre surface, in m/s."""
    max_wheel_speed_mps: float = 0.5
    """Steady tyre speed at |PWM| = 255."""
    pwm_dead_band: int = 20
    """|PWM| below this does not turn the motor; speed rises linearly from here to 255."""
    motor_tau_s: float = 0.05
    """First-order time constant of each wheel's speed towards its PWM's steady speed."""
    chassis_mass_kg: float = 0.3
    chassis_length_m: float = 0.12
    chassis_width_m: float = 0.10
    chassis_forward_m: float = 0.02
    """How far the chassis box's centre lies ahead of the axle (the caster is behind)."""
    grip_force_n: float = 2.4
    """Largest force the tyres transmit before slipping (about mu * m * g, mu = 0.8)."""
    grip_torque_nm: float = 0.12
    """Largest turning torque the tyres transmit (grip force times half the wheel base)."""
    wall_friction: float = 0.4
    sensor_forward_m: float = 0.07
    """Distance of the sensor row ahead of the axle."""
    sensor_lateral_m: tuple[float, float, float, float] = (0.021, 0.007, -0.007, -0.021)
    """Lateral offset of sensors 1..4 (+ = left); sensor 1 is the leftmost."""
    sensor_radius_m: float = 0.003
    """Radius of the floor disc one sensor sees."""
    sensor_raster_m: float = 0.001
    """Sample spacing inside the sensor disc (and of the precomputed line raster)."""
    adc_white: int = 80
    adc_black: int = 920
    adc_noise: float = 8.0
    """Gaussian noise sigma of each reading, ADC counts."""
    seed: int = 0
    """Seed of the sensor-noise generator used until ``reset(seed=...)``."""

    def __post_init__(self) -> None:
        for name, rule in _NUMBER_RULES.items():
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or (rule == "positive" and value <= 0)
                or (rule == "non-negative" and value < 0)
            ):
                raise ConfigError(f"WorldConfig.{name} is {value!r}; it must be a {rule} number")
        for name in ("substeps", "pwm_dead_band", "adc_white", "adc_black", "seed"):
            if type(getattr(self, name)) is not int:
                raise ConfigError(
                    f"WorldConfig.{name} is {getattr(self, name)!r}; it must be an int"
                )
        if self.substeps < 1:
            raise ConfigError(f"WorldConfig.substeps is {self.substeps}; it must be at least 1")
        if not 0 <= self.pwm_dead_band < 255:
            raise ConfigError(f"WorldConfig.pwm_dead_band is {self.pwm_dead_band}; allowed 0..254")
        if not 0 <= self.adc_white < self.adc_black <= 1023:
            raise ConfigError(
                f"WorldConfig.adc_white={self.adc_white}, adc_black={self.adc_black}; "
                "they must satisfy 0 <= adc_white < adc_black <= 1023"
            )
        lateral = self.sensor_lateral_m
        if len(lateral) != 4 or not all(
            isinstance(v, (int, float)) and math.isfinite(v) for v in lateral
        ):
            raise ConfigError(
                f"WorldConfig.sensor_lateral_m is {lateral!r}; it must be 4 finite numbers"
            )
        if list(lateral) != sorted(lateral, reverse=True):
            raise ConfigError(
                f"WorldConfig.sensor_lateral_m is {lateral!r}; sensor 1 must be leftmost "
                "(offsets in decreasing order)"
            )
        if self.seed < 0:
            raise ConfigError(f"WorldConfig.seed is {self.seed}; it must not be negative")

    @property
    def substep_s(self) -> float:
        return self.dt_s / self.substeps
