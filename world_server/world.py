"""The simulated world without any networking: static map, robots, obstacles, batteries, one ``step()``.

``World(load_map("paper"), seed=1)`` builds the pymunk space; ``add_robot`` gives a robot a body at a
spawn pose; ``command`` sets its target velocity; ``step`` advances ``dt`` simulated seconds and returns
what happened. The server wraps this in Zenoh; the bench and unit tests use it directly.

Per step the per-body work is vectorised: the control bodies' velocities are written for all bodies at
once with ``pymunk.batch`` (reading the others' velocities back unchanged), and the robots' poses and
velocities come back the same way; batteries, docking and obstacle steering are numpy array operations.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.autogeometry
import pymunk.batch as pb
import pymunk.util

from .battery import BatteryBank, electrical_power
from .bodies import (
    CAT_OBSTACLE,
    CAT_ROBOT,
    CAT_WALL,
    COLL_OBSTACLE,
    COLL_ROBOT,
    COLL_WALL,
    Drive,
    Robot,
    RobotSpec,
    make_robot,
)
from .maps import WorldMap, ZoneSpec
from .obstacles import Crowd
from .params import Params
from .sensors import CollisionLog, RayCaster, Scanner

log = logging.getLogger("btfleet.world")

_GET = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_SET = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_ANYTHING = pymunk.ShapeFilter(mask=CAT_WALL | CAT_ROBOT | CAT_OBSTACLE)
_WALL_THICKNESS = 1.0
#: A robot driving slower than this (m/s) stands: a contact then is something walking into it.
_STOPPED_V = 0.02


@dataclass
class Event:
    """Something the server turns into a WorldEvent: kind, robot id, the other party, free text."""

    kind: str
    robot: str | None = None
    other: str = ""
    detail: str = ""


class World:
    def __init__(self, wmap: WorldMap, seed: int = 0, params: Params | None = None, obstacles: int | None = None):
        self.map = wmap
        self.params = params or wmap.params
        p = self.params.world
        self.dt, self.substeps = p.dt, p.substeps
        self.space = pymunk.Space()
        self.space.collision_slop = p.collision_slop
        self.static_shapes = self._add_static(wmap)
        self.rng = np.random.default_rng(seed)
        self.crowd = Crowd(self.space, self._zones(obstacles), self.rng, p.motor_accel)
        self.robots: list[Robot] = []
        self.by_id: dict[str, Robot] = {}
        self.drive = Drive()
        self.battery = BatteryBank(self.params.battery)
        self.scanner = Scanner(self.params.sensors)
        #: Every robot's rays, cast together once per step (``scan``).
        self.caster = RayCaster(self.scanner, self.static_shapes)
        self._scans: tuple[tuple, np.ndarray] | None = None
        self.collisions = CollisionLog()
        #: For each new contact in ``collisions.new``: whether the robot itself was driving (not standing).
        self._contact_moving: list[bool] = []
        self._who: dict[pymunk.Shape, tuple[str, int | str]] = {s: ("obstacle", oid) for s, oid in self._obstacles()}
        self._handlers()
        docks = [(s.id, i, x, y) for s in wmap.stations for i, (x, y) in enumerate(s.docks)]
        self.dock_ids = [(sid, i) for sid, i, _, _ in docks]
        self.dock_xy = np.array([(x, y) for _, _, x, y in docks], float).reshape(len(docks), 2)
        self.steps = 0
        self.pose = np.zeros((0, 3))
        self.vel = np.zeros((0, 2))
        self.odometer = np.zeros(0)
        self.docked = np.zeros(0, bool)
        self.dock_index = np.zeros(0, int)
        self.immobile = np.zeros(0, bool)
        self._reindex()
        self.obstacle_xy = self._read()[self._obs_rows, 1:3].copy()

    @property
    def t(self) -> float:
        """Simulated seconds: steps * dt (no accumulated rounding)."""
        return self.steps * self.dt

    # Building ----------------------------------------------------------------------------------------------------
    def _add_static(self, wmap: WorldMap) -> list[pymunk.Shape]:
        body = self.space.static_body
        x0, y0, x1, y1 = wmap.bounds
        k = _WALL_THICKNESS
        frame = [(x0 - k, y0 - k, x1 + k, y0), (x0 - k, y1, x1 + k, y1 + k), (x0 - k, y0, x0, y1), (x1, y0, x1 + k, y1)]
        shapes: list[pymunk.Shape] = []
        for rx0, ry0, rx1, ry1 in [*wmap.rects, *frame]:
            shapes.append(pymunk.Poly(body, [(rx0, ry0), (rx1, ry0), (rx1, ry1), (rx0, ry1)]))
        for poly in wmap.polygons:
            shapes.extend(pymunk.Poly(body, part) for part in _convex_parts(poly))
        for shape in shapes:
            shape.friction = self.params.world.friction
            shape.collision_type = COLL_WALL
            shape.filter = pymunk.ShapeFilter(categories=CAT_WALL)
        self.space.add(*shapes)
        return shapes

    def _zones(self, obstacles: int | None) -> list[ZoneSpec]:
        """The map's zones, or ``obstacles`` bodies spread round-robin over them (the whole map if none)."""
        zones = self.map.zones
        if obstacles is None:
            return zones
        from dataclasses import replace

        from .params import ObstacleParams

        if not zones:
            zones = [ZoneSpec(rect=self.map.bounds, obstacle=ObstacleParams())]
        counts = [obstacles // len(zones) + (1 if i < obstacles % len(zones) else 0) for i in range(len(zones))]
        return [ZoneSpec(z.rect, replace(z.obstacle, count=c)) for z, c in zip(zones, counts, strict=True)]

    def _obstacles(self):
        return zip(self.crowd.shapes, self.crowd.ids, strict=True)

    def _handlers(self) -> None:
        def begin(kind: str):
            def callback(arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
                a, b = arbiter.shapes
                for mine, other in ((a, b), (b, a)):
                    who = self._who.get(mine)
                    if who is not None and who[0] == "robot":
                        before = len(self.collisions.new)
                        self.collisions.begin(int(who[1]), kind, self._name(other))
                        if len(self.collisions.new) > before:  # a new contact: was this robot driving?
                            self._contact_moving.append(abs(float(self.drive.v[int(who[1])])) > _STOPPED_V)

            return callback

        def separate(kind: str):
            def callback(arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
                for shape in arbiter.shapes:
                    who = self._who.get(shape)
                    if who is not None and who[0] == "robot":
                        self.collisions.separate(int(who[1]), kind)

            return callback

        for other, kind in ((COLL_WALL, "wall"), (COLL_ROBOT, "robot"), (COLL_OBSTACLE, "obstacle")):
            self.space.on_collision(COLL_ROBOT, other, begin=begin(kind), separate=separate(kind))

    def _name(self, shape: pymunk.Shape) -> str:
        who = self._who.get(shape)
        if who is None:
            return "wall"
        return self.robots[int(who[1])].spec.id if who[0] == "robot" else str(who[1])

    # Robots ------------------------------------------------------------------------------------------------------
    def add_robot(
        self,
        spec: RobotSpec,
        pose: tuple[float, float, float] | None = None,
        capacity_wh: float | None = None,
        health: float | None = None,
        initial_pct: float | None = None,
    ) -> Robot:
        """Give ``spec`` a body at ``pose`` (or at ``spawn_pose``); raises ValueError if there is no room."""
        if spec.id in self.by_id:
            raise ValueError(f"robot {spec.id!r} already has a body")
        problem = spec.problem()
        if problem:
            raise ValueError(problem)
        if pose is None:
            pose = self.spawn_pose(spec.radius)
            if pose is None:
                raise ValueError("no free spawn pose, dock or free point for a robot of this radius")
        elif not self.is_free(pose[0], pose[1], spec.radius):
            raise ValueError(f"spawn ({pose[0]:g}, {pose[1]:g}) is blocked or outside the map")
        robot = make_robot(self.space, spec, len(self.robots), pose, self.params.world)
        self.robots.append(robot)
        self.by_id[spec.id] = robot
        self._who[robot.shape] = ("robot", robot.index)
        self.drive.add(spec, self.t)
        self.battery.add(capacity_wh, health, initial_pct)
        self.pose = np.vstack([self.pose, pose])
        self.vel = np.vstack([self.vel, (0.0, 0.0)])
        self.odometer = np.append(self.odometer, 0.0)
        self.docked = np.append(self.docked, False)
        self.dock_index = np.append(self.dock_index, -1)
        self.immobile = np.append(self.immobile, False)
        self._reindex()
        return robot

    def is_free(self, x: float, y: float, radius: float) -> bool:
        x0, y0, x1, y1 = self.map.bounds
        if not (x0 + radius <= x <= x1 - radius and y0 + radius <= y <= y1 - radius):
            return False
        return self.space.point_query_nearest((x, y), radius + 0.05, _ANYTHING) is None

    def free_near(self, pose: tuple[float, float, float], radius: float) -> tuple[float, float, float] | None:
        """``pose`` if a body of ``radius`` fits there, else the nearest free point on rings up to 1 m away
        (a robot respawned where it was may touch a wall or another robot)."""
        x, y, th = pose
        if self.is_free(x, y, radius):
            return pose
        for ring in np.arange(0.1, 1.01, 0.1):
            for a in np.linspace(0.0, math.tau, 16, endpoint=False):
                px, py = x + ring * math.cos(a), y + ring * math.sin(a)
                if self.is_free(px, py, radius):
                    return (float(px), float(py), th)
        return None

    def spawn_pose(self, radius: float) -> tuple[float, float, float] | None:
        """The first free map spawn, else the first free station dock (facing its station), else a random point."""
        for x, y, th in self.map.spawns:
            if self.is_free(x, y, radius):
                return (x, y, th)
        for station in self.map.stations:
            facing = math.atan2(math.sin(station.pose[2] + math.pi), math.cos(station.pose[2] + math.pi))
            for x, y in station.docks:
                if self.is_free(x, y, radius):
                    return (x, y, facing)
        x0, y0, x1, y1 = self.map.bounds
        for _ in range(500):
            x, y = float(self.rng.uniform(x0, x1)), float(self.rng.uniform(y0, y1))
            if self.is_free(x, y, radius + 0.1):
                return (x, y, float(self.rng.uniform(-math.pi, math.pi)))
        return None

    def command(self, robot_id: str, v: float, w: float) -> tuple[str, str]:
        """Set a robot's target velocity; returns (kind, text) of why it was refused, ("", "") when accepted."""
        robot = self.by_id.get(robot_id)
        if robot is None:
            return "unknown_robot", f"unknown robot {robot_id!r}"
        kind, text = self.drive.check(robot.index, v, w)
        if not kind:
            self.drive.command(robot.index, v, w, self.t)
        return kind, text

    # Stepping ----------------------------------------------------------------------------------------------------
    def _reindex(self) -> None:
        """Rows of every body in pymunk's batch order (it changes only when bodies are added)."""
        buf = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, buf)
        row = {bid: i for i, bid in enumerate(memoryview(buf.int_buf()).cast("P").tolist())}
        self._rows = np.array([row[r.body.id] for r in self.robots], int)
        self._ctrl_rows = np.array([row[r.control.id] for r in self.robots], int)
        self._obs_rows = np.array([row[b.id] for b in self.crowd.bodies], int)
        self._obs_ctrl_rows = np.array([row[b.id] for b in self.crowd.controls], int)
        self._get_buf = pb.Buffer()
        self._out = np.zeros((len(row), 3))
        self._set_buf = pb.Buffer()
        self._set_buf.set_float_buf(self._out)

    def _read(self) -> np.ndarray:
        """(bodies, 6) rows: angle, x, y, vx, vy, angular velocity."""
        self._get_buf.clear()
        pb.get_space_bodies(self.space, _GET, self._get_buf)
        return np.frombuffer(self._get_buf.float_buf(), np.float64).reshape(-1, 6)

    def _aim(self, data: np.ndarray, h: float) -> None:
        """Point every control body along the robot's mid-substep heading at the commanded speed."""
        out = self._out
        out[:] = data[:, 3:6]
        if len(self.robots):
            heading = data[self._rows, 0] + self.drive.w * (0.5 * h)
            out[self._ctrl_rows, 0] = self.drive.v * np.cos(heading)
            out[self._ctrl_rows, 1] = self.drive.v * np.sin(heading)
            out[self._ctrl_rows, 2] = self.drive.w
        if len(self.crowd):
            out[self._obs_ctrl_rows, 0:2] = self.crowd.velocity
        pb.set_space_bodies(self.space, _SET, self._set_buf)

    def step(self) -> list[Event]:
        """Advance one step of ``dt`` simulated seconds; return the step's events."""
        p = self.params.world
        dt, h = self.dt, self.dt / self.substeps
        self.drive.ramp(self.t, dt, p.cmd_timeout, self.immobile)
        self.crowd.plan(self.obstacle_xy, dt)
        for _ in range(self.substeps):
            self._aim(self._read(), h)
            self.space.step(h)
        data = self._read()
        self.steps += 1
        self.obstacle_xy = data[self._obs_rows, 1:3].copy()
        if not self.robots:
            return []
        return self._update_robots(data[self._rows], dt)

    def _update_robots(self, rows: np.ndarray, dt: float) -> list[Event]:
        p = self.params.world
        theta = rows[:, 0]
        v = rows[:, 3] * np.cos(theta) + rows[:, 4] * np.sin(theta)
        w = rows[:, 5]
        self.odometer += np.hypot(rows[:, 1] - self.pose[:, 0], rows[:, 2] - self.pose[:, 1])
        accel, alpha = (v - self.vel[:, 0]) / dt, (w - self.vel[:, 1]) / dt
        self.pose = np.column_stack([rows[:, 1], rows[:, 2], theta])
        self.vel = np.column_stack([v, w])
        specs = [r.spec for r in self.robots]
        mass = np.array([s.mass for s in specs])
        inertia = np.array([s.inertia for s in specs])
        radius = np.array([s.radius for s in specs])
        power = electrical_power(mass, inertia, radius, v, w, accel, alpha, self.params.battery)
        events = self._dock(v, w, p)
        self.battery.step(power, self.docked, dt)
        empty = self.battery.empty
        for i in np.flatnonzero(empty & ~self.immobile):
            events.append(Event("battery_empty", self.robots[i].spec.id, detail="battery at 0 %: immobile"))
        self.immobile = empty.copy()
        moving, self._contact_moving = self._contact_moving, []
        for (index, kind, other), driving in zip(self.collisions.take(), moving, strict=True):
            robot = self.robots[index]
            robot.collisions[kind] += 1
            detail = kind
            if kind == "obstacle":  # a person may walk into a robot that stopped for it: counted apart
                split = "obstacle_moving" if driving else "obstacle_stopped"
                robot.collisions[split] += 1
                detail = f"obstacle ({'robot moving' if driving else 'robot stopped'})"
            events.append(Event("collision", robot.spec.id, other, detail))
        return events

    def _dock(self, v: np.ndarray, w: np.ndarray, p) -> list[Event]:
        events: list[Event] = []
        if not len(self.dock_xy):
            return events
        d = np.hypot(self.pose[:, None, 0] - self.dock_xy[None, :, 0], self.pose[:, None, 1] - self.dock_xy[None, :, 1])
        nearest = np.argmin(d, axis=1)
        close = d[np.arange(len(d)), nearest] <= p.dock_radius
        still = (np.abs(v) <= p.dock_max_speed) & (np.abs(w) <= 4 * p.dock_max_speed)
        docked = close & still
        index = np.where(docked, nearest, -1)
        for i in np.flatnonzero(index != self.dock_index):
            robot = self.robots[i]
            if self.dock_index[i] >= 0:
                sid, k = self.dock_ids[self.dock_index[i]]
                events.append(Event("undocked", robot.spec.id, sid, f"dock {k}"))
                robot.dock = None
            if index[i] >= 0:
                sid, k = self.dock_ids[index[i]]
                events.append(Event("docked", robot.spec.id, sid, f"dock {k}"))
                robot.dock = (sid, k)
        self.docked, self.dock_index = docked, index
        return events

    def scan(self, index: int):
        """Robot ``index``'s range scan now: the rays of every robot are cast together, once per step and
        pose (``sensors.RayCaster``, Chipmunk's query rules in numpy)."""
        key = (self.steps, self.pose.tobytes())
        if self._scans is None or self._scans[0] != key:
            circles = np.vstack([self.pose[:, :2], self.obstacle_xy.reshape(-1, 2)])
            radii = np.array([r.shape.radius for r in self.robots] + [s.radius for s in self.crowd.shapes], float)
            owner = np.concatenate([np.arange(len(self.robots)), np.full(len(self.crowd.shapes), -1)])
            self._scans = (key, self.caster.ranges(self.pose, circles, radii, owner))
        return self.scanner.message(self._scans[1][index].tolist())


def _convex_parts(poly: list[tuple[float, float]]) -> list[list[tuple[float, float]]]:
    """A polygon as convex pieces for pymunk (which would otherwise use its convex hull)."""
    pts = [tuple(p) for p in poly]
    if len(pts) == 3 or pymunk.util.is_convex(pts):
        return [pts]
    area = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1], strict=True))
    if area < 0:
        pts = pts[::-1]
    try:
        parts = pymunk.autogeometry.convex_decomposition([*pts, pts[0]], 0.01)
        return [[(v.x, v.y) for v in part] for part in parts]
    except Exception as exc:  # a self-intersecting outline: its hull is the honest fallback
        log.warning("polygon %s is not decomposable (%s); using its convex hull", pts, exc)
        return [pts]
