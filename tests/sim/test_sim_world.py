"""LineWorld: determinism, motor model, turning, walls, sensors, teleport, input checks."""

from __future__ import annotations

import dataclasses
import itertools
import math
import subprocess
import sys
from collections.abc import Sequence

import numpy as np
import pytest

from sim.config import WorldConfig
from sim.errors import ConfigError, DriveError, PoseError, SimError
from sim.motor import pwm_to_speed
from sim.track import load_track
from sim.world import LineWorld, Observation

CONFIG = WorldConfig()
OPEN_FLOOR = (1.0, 0.75, 0.0)  # the middle of the oval: far from the line and walls


def _run(world: LineWorld, seed: int, pwm: Sequence[tuple[int, int]]) -> list[Observation]:
    observations = [world.reset(seed=seed, pose=world.track.pose_at(0.0))]
    observations += [world.step(left, right) for left, right in pwm]
    return observations


def _random_pwm(count: int) -> list[tuple[int, int]]:
    rng = np.random.default_rng(1234)
    return [(int(a), int(b)) for a, b in rng.integers(-255, 256, size=(count, 2))]


def test_same_seed_same_observations() -> None:
    pwm = _random_pwm(300)
    track = load_track("oval")
    first = _run(LineWorld(track), 7, pwm)
    world = LineWorld(track)
    _run(world, 99, _random_pwm(50))  # a history that reset must wipe out
    second = _run(world, 7, pwm)
    assert first == second


def test_different_seed_different_noise_same_motion() -> None:
    pwm = _random_pwm(100)
    world = LineWorld(load_track("oval"))
    a = _run(world, 1, pwm)
    b = _run(world, 2, pwm)
    assert [o.adc for o in a] != [o.adc for o in b]
    assert [o.pose for o in a] == [o.pose for o in b]  # noise never moves the robot


def test_time_is_integer_ms_from_zero() -> None:
    world = LineWorld(load_track("oval"))
    assert world.reset().t_ms == 0
    assert [world.step(0, 0).t_ms for _ in range(3)] == [10, 20, 30]
    assert world.t_ms == 30


def test_straight_drive_follows_the_motor_lag() -> None:
    world = LineWorld(load_track("oval"))
    world.reset(pose=OPEN_FLOOR)
    target = pwm_to_speed(150, CONFIG.max_wheel_speed_mps, CONFIG.pwm_dead_band)
    assert target == pytest.approx(0.5 * (150 - 20) / (255 - 20))
    for k in range(1, 41):
        observation = world.step(150, 150)
        expected = target * (1.0 - math.exp(-k * CONFIG.dt_s / CONFIG.motor_tau_s))
        left, right = observation.wheel_speeds_mps
        assert left == pytest.approx(expected, rel=0.02, abs=1e-3)
        assert right == pytest.approx(left, abs=1e-9)
    assert left == pytest.approx(target, rel=0.01)
    # Driven along +x: no sideways drift and no turn.
    x, y, theta = observation.pose
    assert y == pytest.approx(OPEN_FLOOR[1], abs=1e-9) and theta == pytest.approx(0.0, abs=1e-9)
    assert x - OPEN_FLOOR[0] == pytest.approx(
        target * (0.4 - CONFIG.motor_tau_s * (1 - math.exp(-0.4 / CONFIG.motor_tau_s))), rel=0.02
    )


def test_dead_band_does_not_move() -> None:
    world = LineWorld(load_track("oval"))
    world.reset(pose=OPEN_FLOOR)
    for _ in range(50):
        observation = world.step(CONFIG.pwm_dead_band - 1, -(CONFIG.pwm_dead_band - 1))
    assert observation.pose == pytest.approx(OPEN_FLOOR)


@pytest.mark.parametrize(("pwm", "sign"), [((0, 150), 1.0), ((150, 0), -1.0)])
def test_pivot_turns(pwm: tuple[int, int], sign: float) -> None:
    world = LineWorld(load_track("oval"))
    world.reset(pose=OPEN_FLOOR)
    headings = [world.step(*pwm).pose[2] for _ in range(50)]
    assert all(sign * (b - a) > 0 for a, b in itertools.pairwise(headings[5:]))
    # A pivot turn: the stopped wheel stays put, the other one drives.
    left, right = world.observation.wheel_speeds_mps
    still, moving = (left, right) if sign > 0 else (right, left)
    assert still == pytest.approx(0.0, abs=1e-3) and moving > 0.25


def _chassis_inside(
    pose: tuple[float, float, float], field: tuple[float, float, float, float]
) -> bool:
    x, y, theta = pose
    front = CONFIG.chassis_forward_m + CONFIG.chassis_length_m / 2
    back = CONFIG.chassis_forward_m - CONFIG.chassis_length_m / 2
    half = CONFIG.chassis_width_m / 2
    slop = 0.002  # contact solver overlap allowed
    for lx, ly in ((back, -half), (front, -half), (front, half), (back, half)):
        px = x + lx * math.cos(theta) - ly * math.sin(theta)
        py = y + lx * math.sin(theta) + ly * math.cos(theta)
        if not (
            field[0] - slop <= px <= field[2] + slop and field[1] - slop <= py <= field[3] + slop
        ):
            return False
    return True


def test_pushing_into_a_wall_gets_stuck() -> None:
    track = load_track("oval")
    world = LineWorld(track)
    world.reset(pose=(1.85, 0.75, 0.0))  # facing the right wall, 7 cm from it
    poses = [world.step(255, 255).pose for _ in range(500)]  # 5 s full power
    assert all(_chassis_inside(p, track.field) for p in poses)
    assert math.dist(poses[100][:2], poses[-1][:2]) < 0.005  # after reaching it, it stays
    assert abs(poses[-1][2]) < 0.01
    assert world.observation.stuck
    assert max(abs(v) for v in world.observation.wheel_speeds_mps) < 0.01


def test_driving_at_a_wall_at_an_angle_stays_inside() -> None:
    track = load_track("oval")
    world = LineWorld(track)
    world.reset(pose=(1.8, 0.6, math.radians(-30)))
    poses = [world.step(255, 200).pose for _ in range(500)]
    assert all(_chassis_inside(p, track.field) for p in poses)


def test_not_stuck_when_driving_freely() -> None:
    world = LineWorld(load_track("oval"))
    world.reset(pose=OPEN_FLOOR)
    assert not any(world.step(150, 150).stuck for _ in range(50))


def _sensor_over_line(world: LineWorld, sensor: int, samples: int = 200) -> list[float]:
    """Mean readings with sensor `sensor` (0-based) right over the bottom straight's centre."""
    x, y, _ = world.track.pose_at(0.2)  # bottom straight of the oval, heading +x
    lateral = CONFIG.sensor_lateral_m[sensor]
    world.reset(seed=5, pose=(x - CONFIG.sensor_forward_m, y - lateral, 0.0))
    readings = [world.step(0, 0).adc for _ in range(samples)]
    means: list[float] = np.mean(readings, axis=0).tolist()
    return means


@pytest.mark.parametrize("sensor", range(4))
def test_only_the_sensor_over_the_line_reads_black(sensor: int) -> None:
    world = LineWorld(load_track("oval"))
    means = _sensor_over_line(world, sensor)
    for k, mean in enumerate(means):
        on_line = (
            abs(CONFIG.sensor_lateral_m[k] - CONFIG.sensor_lateral_m[sensor])
            + CONFIG.sensor_radius_m
        )
        if k == sensor:
            assert mean == pytest.approx(CONFIG.adc_black, abs=3)
        elif on_line > 0.01 + CONFIG.sensor_radius_m:  # whole footprint off the tape
            assert mean == pytest.approx(CONFIG.adc_white, abs=3)


def test_sensor_one_is_the_leftmost() -> None:
    # Robot heading +x just right of the line (line at +y of the robot): only the left
    # side sees it; mirrored, only the right side.
    world = LineWorld(load_track("oval"))
    x, y, _ = world.track.pose_at(0.2)
    left = world.reset(seed=3, pose=(x - CONFIG.sensor_forward_m, y - 0.021, 0.0)).adc
    right = world.reset(seed=3, pose=(x - CONFIG.sensor_forward_m, y + 0.021, 0.0)).adc
    assert left[0] > 800 and max(left[1:]) < 200
    assert right[3] > 800 and max(right[:3]) < 200


def test_white_floor_reads_adc_white_with_the_configured_noise() -> None:
    world = LineWorld(load_track("oval"))
    world.reset(seed=11, pose=OPEN_FLOOR)
    readings = np.array([world.step(0, 0).adc for _ in range(500)], dtype=float)
    assert readings.mean() == pytest.approx(CONFIG.adc_white, abs=1.0)
    assert readings.std() == pytest.approx(CONFIG.adc_noise, rel=0.1)
    assert readings.min() >= 0 and readings.max() <= 1023


def test_adc_is_clipped_to_ten_bits() -> None:
    config = WorldConfig(adc_white=5, adc_black=1020, adc_noise=50.0)
    world = LineWorld(load_track("oval"), config)
    world.reset(seed=1, pose=OPEN_FLOOR)
    readings = [v for _ in range(200) for v in world.step(0, 0).adc]
    assert min(readings) == 0 and all(0 <= v <= 1023 and type(v) is int for v in readings)


def test_teleport_puts_the_robot_down_at_rest_and_time_runs_on() -> None:
    world = LineWorld(load_track("oval"))
    world.reset(pose=world.track.pose_at(0.0))
    for _ in range(100):
        world.step(200, 200)
    before = world.t_ms
    observation = world.teleport(world.track.home)
    assert observation.t_ms == before
    assert observation.pose == pytest.approx(world.track.home)
    assert observation.wheel_speeds_mps == pytest.approx((0.0, 0.0))
    assert observation.progress_m == 0.0
    assert world.step(0, 0).pose == pytest.approx(world.track.home)  # nothing left moving
    assert world.t_ms == before + 10


def test_pwm_is_clamped() -> None:
    world = LineWorld(load_track("oval"))
    a = _run(world, 1, [(255, 200)] * 50)
    b = _run(world, 1, [(1000, 200)] * 50)
    c = _run(world, 1, [(np.int16(255), np.int64(200))] * 50)  # type: ignore[list-item]
    assert a == b == c


@pytest.mark.parametrize("bad", [1.5, True, "100", None])
def test_pwm_must_be_an_int(bad: object) -> None:
    world = LineWorld(load_track("oval"))
    with pytest.raises(DriveError, match="pwm_right"):
        world.step(0, bad)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "pose", [(1.95, 0.75, 0.0), (0.01, 0.01, 1.0), (1.0, float("nan"), 0.0), (1.0, 0.75)]
)
def test_bad_pose_is_refused(pose: tuple[float, ...]) -> None:
    world = LineWorld(load_track("oval"))
    with pytest.raises(PoseError):
        world.reset(pose=pose)  # type: ignore[arg-type]
    with pytest.raises(PoseError):
        world.teleport(pose)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "change",
    [
        {"dt_s": 0.0},
        {"substeps": 0},
        {"adc_white": 950},
        {"sensor_lateral_m": (-0.021, -0.007, 0.007, 0.021)},
        {"motor_tau_s": float("inf")},
        {"seed": -1},
        {"pwm_dead_band": 255},
    ],
)
def test_bad_config_is_refused(change: dict[str, object]) -> None:
    with pytest.raises(ConfigError) as caught:
        dataclasses.replace(WorldConfig(), **change)  # type: ignore[arg-type]
    assert next(iter(change)) in str(caught.value)
    assert isinstance(caught.value, SimError)


def test_the_physics_reads_and_drives_the_bodies_pymunk_shows() -> None:
    # RobotPhysics calls Chipmunk on pymunk's handles; what it reads and writes must be
    # what pymunk's public properties show of the same bodies, into a wall and back.
    from sim.physics import RobotPhysics

    physics = RobotPhysics(load_track("oval").field, CONFIG, (1.7, 0.75, 0.3))
    chassis, control = physics._chassis, physics._control  # noqa: SLF001
    rng = np.random.default_rng(7)
    for step in range(400):
        left, right = (0.3, 0.3) if step < 150 else tuple(rng.uniform(-0.3, 0.3, 2))
        physics.drive(left, right)
        heading = chassis.angle
        v = 0.5 * (left + right)
        assert tuple(control.velocity) == (v * math.cos(heading), v * math.sin(heading))
        assert control.angular_velocity == (right - left) / CONFIG.wheel_base_m
        physics.step(CONFIG.substep_s)
        x, y, theta, ground_left, ground_right = physics.state()
        vx, vy = chassis.velocity_at_local_point((0.0, 0.0))
        forward = vx * math.cos(chassis.angle) + vy * math.sin(chassis.angle)
        turn = chassis.angular_velocity * CONFIG.wheel_base_m / 2
        assert (x, y) == tuple(chassis.position)
        assert theta == (chassis.angle + math.pi) % (2 * math.pi) - math.pi
        assert (ground_left, ground_right) == (forward - turn, forward + turn)
    assert chassis.position.x > 1.9, "its front reached the wall at x = 2"


# A collection at the worst moment: inside each of the callbacks through which pymunk
# walks a space it frees.  pymunk frees a space while its Python object still holds the
# shapes and joints, so none of them is garbage then; a handle that kept the space
# alive past that point let a collection here finalize them inside Chipmunk's locked
# iteration, and Chipmunk aborts the process.
_COLLECT_WHILE_PYMUNK_FREES = """
import gc
import pymunk._callbacks as callbacks
from pymunk._chipmunk_cffi import ffi
for name in ("ext_cpSpaceShapeIteratorFunc", "ext_cpSpaceConstraintIteratorFunc",
             "ext_cpSpaceBodyIteratorFunc"):
    def collecting(item, data, walk=getattr(callbacks, name)):
        gc.collect()
        return walk(item, data)
    ffi.def_extern(name=name)(collecting)
from sim.track import load_track
from sim.world import LineWorld
world = LineWorld(load_track("oval"))
world.reset(seed=1, pose=(1.7, 0.75, 0.3))
world.step(150, 150)
del world
gc.collect()
print("freed")
"""


def test_a_collection_while_pymunk_frees_an_old_space_does_not_abort() -> None:
    # Each reset builds a fresh space; the old one is freed then, and the last one when
    # the world goes.  In a process of its own: an abort would take pytest with it.
    done = subprocess.run([sys.executable, "-c", _COLLECT_WHILE_PYMUNK_FREES],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-600:]
    assert done.stdout.split() == ["freed"]
