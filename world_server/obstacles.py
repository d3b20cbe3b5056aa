"""Dynamic obstacles (people, carts): bodies that wander between random free points of their zone.

Each obstacle is a dynamic circle pulled by its own kinematic control body through a force-bounded
PivotJoint, like a robot, so it neither passes through walls nor flattens robots. Goals are drawn from
the world's seeded RNG, inside the zone and reachable in a straight line past the static geometry;
on arrival an obstacle pauses, then picks the next goal. One stuck for a while picks a new goal.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from .bodies import CAT_OBSTACLE, CAT_ROBOT, CAT_WALL, COLL_OBSTACLE
from .maps import ZoneSpec

_WALLS = pymunk.ShapeFilter(mask=CAT_WALL)
_ANYTHING = pymunk.ShapeFilter(mask=CAT_WALL | CAT_ROBOT | CAT_OBSTACLE)
ARRIVED_M = 0.1
STUCK_S = 5.0


class Crowd:
    """All dynamic obstacles of a world; obstacle ``i`` is row ``i`` of the arrays."""

    def __init__(self, space: pymunk.Space, zones: list[ZoneSpec], rng: np.random.Generator, motor_accel: float):
        self.space, self.rng = space, rng
        self.ids: list[str] = []
        self.bodies: list[pymunk.Body] = []
        self.controls: list[pymunk.Body] = []
        self.shapes: list[pymunk.Circle] = []
        self.zone_of: list[ZoneSpec] = []
        goals, speeds, radii = [], [], []
        for zone in zones:
            for _ in range(zone.obstacle.count):
                start = self._free_point(zone, zone.obstacle.radius, _ANYTHING)
                if start is None:
                    continue  # no room left in the zone: fewer obstacles rather than overlapping ones
                self._add(zone, start, motor_accel)
                goals.append(start)
                speeds.append(zone.obstacle.speed)
                radii.append(zone.obstacle.radius)
        n = len(self.ids)
        self.goal = np.array(goals, float).reshape(n, 2)
        self.speed = np.array(speeds, float)
        self.radius = np.array(radii, float)
        self.pause_left = np.zeros(n)
        self.velocity = np.zeros((n, 2))
        self.best_dist = np.full(n, np.inf)
        self.since_progress = np.zeros(n)
        for i in range(n):
            self._new_goal(i, np.asarray(self.bodies[i].position))

    def __len__(self) -> int:
        return len(self.ids)

    def _add(self, zone: ZoneSpec, start: tuple[float, float], motor_accel: float) -> None:
        o = zone.obstacle
        body = pymunk.Body(o.mass, math.inf)  # people do not spin
        body.position = start
        shape = pymunk.Circle(body, o.radius)
        shape.collision_type = COLL_OBSTACLE
        shape.filter = pymunk.ShapeFilter(categories=CAT_OBSTACLE)
        shape.friction = 0.3
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = start
        pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
        pivot.max_bias = 0.0
        pivot.max_force = o.mass * motor_accel
        self.space.add(body, shape, control, pivot)
        self.ids.append(f"o{len(self.ids) + 1}")
        self.bodies.append(body)
        self.controls.append(control)
        self.zone_of.append(zone)
        self.shapes.append(shape)

    def _free_point(self, zone: ZoneSpec, radius: float, filt: pymunk.ShapeFilter, tries: int = 50):
        x0, y0, x1, y1 = zone.rect
        for _ in range(tries):
            p = (float(self.rng.uniform(x0 + radius, x1 - radius)), float(self.rng.uniform(y0 + radius, y1 - radius)))
            if self.space.point_query_nearest(p, radius + 0.05, filt) is None:
                return p
        return None

    def _new_goal(self, i: int, pos: np.ndarray) -> None:
        zone, radius = self.zone_of[i], float(self.radius[i])
        for _ in range(30):
            goal = self._free_point(zone, radius, _WALLS, tries=1)
            if goal is not None and self.space.segment_query_first(tuple(pos), goal, radius, _WALLS) is None:
                self.goal[i] = goal
                break
        self.best_dist[i] = np.inf
        self.since_progress[i] = 0.0

    def plan(self, positions: np.ndarray, dt: float) -> None:
        """Set each obstacle's velocity toward its goal for the next step (``positions``: (n, 2))."""
        if not len(self):
            return
        delta = self.goal - positions
        dist = np.hypot(delta[:, 0], delta[:, 1])
        arrived = dist < ARRIVED_M
        progressing = dist < self.best_dist - 0.01
        self.best_dist = np.where(progressing, dist, self.best_dist)
        self.since_progress = np.where(progressing | (self.pause_left > 0), 0.0, self.since_progress + dt)
        for i in np.flatnonzero((arrived & (self.pause_left <= 0)) | (self.since_progress > STUCK_S)):
            if arrived[i] and self.since_progress[i] <= STUCK_S:
                self.pause_left[i] = self.zone_of[i].obstacle.pause_s
            self._new_goal(int(i), positions[i])
        self.pause_left = np.maximum(self.pause_left - dt, 0.0)
        delta = self.goal - positions
        dist = np.maximum(np.hypot(delta[:, 0], delta[:, 1]), 1e-9)
        speed = np.minimum(self.speed, dist / dt)
        speed = np.where(self.pause_left > 0, 0.0, speed)
        self.velocity = delta / dist[:, None] * speed[:, None]
