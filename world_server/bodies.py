"""Differential-drive robots as pymunk bodies, driven through a kinematic control body.

Each robot is a dynamic circle joined to a kinematic *control body* by a PivotJoint (linear velocity) and
a GearJoint (angular velocity), both with ``max_bias = 0`` and a bounded ``max_force``: the world sets the
control body's velocity to the commanded (v, w) and the joints pull the robot along with at most the
motor's force. Walls and other robots push back through the contact solver, so a robot driving into a
wall stops at the wall instead of tunnelling ~0.27 m in, as setting the body velocity directly would.

``Drive`` keeps the per-robot command state as numpy arrays: targets, the acceleration-limited command
actually applied, limits and the time of the last command (for stale-command braking).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk

from .params import WorldParams

#: Collision types (for pymunk's collision handlers) and shape-filter categories (for queries).
COLL_WALL, COLL_ROBOT, COLL_OBSTACLE = 1, 2, 3
CAT_WALL, CAT_ROBOT, CAT_OBSTACLE = 0b001, 0b010, 0b100


@dataclass(frozen=True)
class RobotSpec:
    """A robot's body and limits, as its registration asked."""

    id: str
    radius: float = 0.25
    mass: float = 20.0
    max_v: float = 0.5
    max_w: float = 1.5
    max_acc: float = 0.5

    @property
    def max_alpha(self) -> float:
        """Angular acceleration limit: wheels accelerating at max_acc on a track of about 2 radii."""
        return self.max_acc / self.radius

    @property
    def inertia(self) -> float:
        return pymunk.moment_for_circle(self.mass, 0.0, self.radius)

    def problem(self) -> str | None:
        """Why pymunk cannot simulate this body, or None. The schema allows any radius and mass above 0,
        but a 1e-200 m robot has a moment of inertia of 0.0, and pymunk's step then fails for everyone."""
        if self.radius < MIN_RADIUS_M:
            return f"radius {self.radius:g} m is below the world's smallest robot ({MIN_RADIUS_M:g} m)"
        if self.mass < MIN_MASS_KG:
            return f"mass {self.mass:g} kg is below the world's lightest robot ({MIN_MASS_KG:g} kg)"
        if not (math.isfinite(self.inertia) and self.inertia > 0 and math.isfinite(self.max_alpha)):
            return f"a body of radius {self.radius:g} m and mass {self.mass:g} kg cannot be simulated"
        return None


#: The smallest and lightest robot body the world simulates.
MIN_RADIUS_M = 0.02
MIN_MASS_KG = 0.1


@dataclass
class Robot:
    spec: RobotSpec
    index: int
    body: pymunk.Body
    control: pymunk.Body
    shape: pymunk.Circle
    joints: tuple[pymunk.Constraint, ...]
    #: Robots' own filters make range rays ignore their own shape (shared non-zero group).
    query_filter: pymunk.ShapeFilter
    #: ``obstacle`` split by whether the robot itself was driving (``obstacle_moving``) or standing.
    collisions: dict[str, int] = field(
        default_factory=lambda: {"wall": 0, "robot": 0, "obstacle": 0, "obstacle_moving": 0, "obstacle_stopped": 0}
    )
    dock: tuple[str, int] | None = None
    last_seq: int = -1


def make_robot(space: pymunk.Space, spec: RobotSpec, index: int, pose: tuple[float, float, float], p: WorldParams):
    """Add a robot's body, shape, control body and joints to ``space`` at ``pose``."""
    x, y, theta = pose
    body = pymunk.Body(spec.mass, spec.inertia)
    body.position, body.angle = (x, y), theta
    shape = pymunk.Circle(body, spec.radius)
    shape.friction = p.friction
    shape.collision_type = COLL_ROBOT
    group = index + 1
    shape.filter = pymunk.ShapeFilter(group=group, categories=CAT_ROBOT)
    control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    control.position, control.angle = (x, y), theta
    pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
    pivot.max_bias = 0.0  # match velocities only, never positions
    pivot.max_force = spec.mass * p.motor_accel
    gear = pymunk.GearJoint(control, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = spec.inertia * p.motor_alpha
    space.add(body, shape, control, pivot, gear)
    return Robot(spec, index, body, control, shape, (pivot, gear), pymunk.ShapeFilter(group=group))


class Drive:
    """Per-robot command state as arrays; row ``i`` is robot ``i``."""

    def __init__(self) -> None:
        z = np.zeros(0)
        self.target_v, self.target_w, self.v, self.w = z.copy(), z.copy(), z.copy(), z.copy()
        self.last_cmd_t = z.copy()
        self.max_v, self.max_w, self.max_acc, self.max_alpha = z.copy(), z.copy(), z.copy(), z.copy()

    def add(self, spec: RobotSpec, t: float) -> None:
        for name, value in (
            ("target_v", 0.0),
            ("target_w", 0.0),
            ("v", 0.0),
            ("w", 0.0),
            ("last_cmd_t", t),
            ("max_v", spec.max_v),
            ("max_w", spec.max_w),
            ("max_acc", spec.max_acc),
            ("max_alpha", spec.max_alpha),
        ):
            setattr(self, name, np.append(getattr(self, name), value))

    def check(self, index: int, v: float, w: float) -> tuple[str, str]:
        """(kind, text) of why (v, w) is out of robot ``index``'s limits, or ("", "") when it is fine."""
        if not (math.isfinite(v) and math.isfinite(w)):
            return "non_finite", f"non-finite command v={v} w={w}"
        if abs(v) > self.max_v[index] + 1e-9:
            return "over_limits", f"|v| = {abs(v):g} m/s exceeds max_v {self.max_v[index]:g}"
        if abs(w) > self.max_w[index] + 1e-9:
            return "over_limits", f"|w| = {abs(w):g} rad/s exceeds max_w {self.max_w[index]:g}"
        return "", ""

    def command(self, index: int, v: float, w: float, t: float) -> None:
        self.target_v[index], self.target_w[index], self.last_cmd_t[index] = v, w, t

    def ramp(self, t: float, dt: float, timeout: float, halted: np.ndarray) -> None:
        """Move the applied command toward the target within the acceleration limits.

        A robot whose last command is older than ``timeout``, or that is ``halted`` (empty battery), aims at 0.
        """
        stop = halted | (t - self.last_cmd_t > timeout)
        tv = np.where(stop, 0.0, self.target_v)
        tw = np.where(stop, 0.0, self.target_w)
        dv, dw = self.max_acc * dt, self.max_alpha * dt
        self.v = self.v + np.clip(tv - self.v, -dv, dv)
        self.w = self.w + np.clip(tw - self.w, -dw, dw)
