"""Rigid-body physics of the robot on the walled field (pymunk, top-down, no gravity).

The chassis is a dynamic box.  The two driven wheels and the caster are not bodies of
their own: a kinematic "control body" is given the differential-drive velocity every
substep and is tied to the chassis by a pivot joint at the axle (no sideways slip) and a
gear joint (turn rate).  Both joints have ``max_bias = 0`` so they only act on velocity,
and a force/torque limit that stands in for tyre grip.  Against a wall the joints
saturate and the tyres slip, so a robot pushing a wall stays put instead of passing
through it.
"""

from __future__ import annotations

import math

import pymunk
from pymunk._chipmunk_cffi import ffi as _ffi
from pymunk._chipmunk_cffi import lib as _cp

from sim.config import WorldConfig
from sim.errors import PoseError

# Every substep reads and writes the bodies through Chipmunk's own functions, on
# pointers borrowed from the handles pymunk keeps (``Body._body``, ``Space._space``),
# with the same library handle pymunk calls them through.  Each public property is a
# Python call (through a typing mixin's ``__setattr__`` for the setters, a Vec2d built
# for the vectors) around that same C call, and ``Space.step`` checks the bodies added
# since the last step and adds what its callbacks deferred, neither of which this space
# ever has: together a tenth of a sweep's run.  The arithmetic and the order of the
# calls are those of the properties, so a run is bit for bit what it was (the stored
# runs' test says so).  These names are pymunk's since 6.x; pyproject caps pymunk below
# the next major version for them.

# pymunk's defaults assume pixel units; in metres a 0.1 slop would allow 10 cm overlap.
_COLLISION_SLOP_M = 0.0005
_WALL_RADIUS_M = 0.01


class RobotPhysics:
    """The pymunk space with the field walls and the robot; pose = axle centre + heading."""

    def __init__(
        self,
        field: tuple[float, float, float, float],
        config: WorldConfig,
        pose: tuple[float, float, float],
    ) -> None:
        self._field = field
        self._config = config
        self._half_base = config.wheel_base_m / 2.0
        front = config.chassis_forward_m + config.chassis_length_m / 2.0
        back = config.chassis_forward_m - config.chassis_length_m / 2.0
        half_width = config.chassis_width_m / 2.0
        self._outline = (
            (back, -half_width),
            (front, -half_width),
            (front, half_width),
            (back, half_width),
        )
        self.place(*pose)

    def fits(self, x: float, y: float, theta: float) -> bool:
        """Whether the chassis at this pose lies wholly inside the field."""
        xmin, ymin, xmax, ymax = self._field
        c, s = math.cos(theta), math.sin(theta)
        for lx, ly in self._outline:
            px = x + c * lx - s * ly
            py = y + s * lx + c * ly
            if not (xmin < px < xmax and ymin < py < ymax):
                return False
        return True

    def place(self, x: float, y: float, theta: float) -> None:
        """Put the robot at rest at a pose, in a fresh space.

        A fresh space drops the solver's warm-start impulses and cached contacts, so what
        follows depends only on the pose, never on what happened before.
        """
        if not self.fits(x, y, theta):
            raise PoseError(
                f"pose ({x:.4f}, {y:.4f}, {theta:.4f}) puts the chassis outside the field "
                f"{list(self._field)}"
            )
        config = self._config
        space = pymunk.Space()
        space.collision_slop = _COLLISION_SLOP_M
        self._add_walls(space)

        chassis = pymunk.Body()
        box = pymunk.Poly(chassis, self._outline)
        box.mass = config.chassis_mass_kg
        box.friction = config.wall_friction
        box.elasticity = 0.0
        chassis.position = (x, y)
        chassis.angle = theta
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = (x, y)
        control.angle = theta
        pivot = pymunk.PivotJoint(control, chassis, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = config.grip_force_n
        gear = pymunk.GearJoint(control, chassis, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = config.grip_torque_nm
        space.add(chassis, box, control, pivot, gear)

        # The pymunk objects own the Chipmunk memory; the handles below only borrow it.
        # pymunk frees a space while the space's Python object still holds its shapes and
        # joints, so none of them is garbage yet.  A handle that owned the space too made
        # it outlive those containers, and a collection while it was then freed met their
        # finalizers inside Chipmunk's iteration over the space, which aborts the process.
        self._space = space
        self._chassis = chassis
        self._control = control
        self._cp_space = _ffi.cast("cpSpace *", space._space)
        self._cp_chassis = _ffi.cast("cpBody *", chassis._body)
        self._cp_control = _ffi.cast("cpBody *", control._body)

    def _add_walls(self, space: pymunk.Space) -> None:
        xmin, ymin, xmax, ymax = self._field
        r = _WALL_RADIUS_M
        # Centred one radius outside the field so the walls' inner faces are its edges.
        corners = (
            (xmin - r, ymin - r),
            (xmax + r, ymin - r),
            (xmax + r, ymax + r),
            (xmin - r, ymax + r),
        )
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            wall = pymunk.Segment(space.static_body, a, b, r)
            wall.friction = self._config.wall_friction
            wall.elasticity = 0.0
            space.add(wall)

    def drive(self, left_mps: float, right_mps: float) -> None:
        """Ask for these tyre speeds during the next substep (grip permitting)."""
        v = 0.5 * (left_mps + right_mps)
        heading = _cp.cpBodyGetAngle(self._cp_chassis)
        control = self._cp_control
        _cp.cpBodySetVelocity(control, (v * math.cos(heading), v * math.sin(heading)))
        _cp.cpBodySetAngularVelocity(control, (right_mps - left_mps) / self._config.wheel_base_m)

    def step(self, substep_s: float) -> None:
        _cp.cpSpaceStep(self._cp_space, substep_s)

    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the axle centre; heading wrapped to [-pi, pi)."""
        x, y, theta, _, _ = self.state()
        return x, y, theta

    def state(self) -> tuple[float, float, float, float, float]:
        """(x, y, heading, left, right): the axle centre's pose and the ground
        speeds of the left and right wheel contact points along the heading.

        One call per step reads each of the chassis' values once, straight from Chipmunk;
        the arithmetic is that of the pose and the wheel speeds, in the same order.
        """
        chassis = self._cp_chassis
        position = _cp.cpBodyGetPosition(chassis)
        x, y = position.x, position.y
        angle = _cp.cpBodyGetAngle(chassis)
        theta = (angle + math.pi) % (2.0 * math.pi) - math.pi
        velocity = _cp.cpBodyGetVelocityAtLocalPoint(chassis, (0.0, 0.0))
        vx, vy = velocity.x, velocity.y
        forward = vx * math.cos(angle) + vy * math.sin(angle)
        turn = _cp.cpBodyGetAngularVelocity(chassis) * self._half_base
        return x, y, theta, forward - turn, forward + turn
