"""Path following and reactive avoidance: waypoints in, (v, w) velocity commands out.

Pure pursuit steers towards a carrot on the path; a DWA-style sampler then picks
the admissible (v, w) closest to that wish that keeps clear of what the range
scan sees (walls, robots, people). A robot that makes no progress for a while
backs off and asks for a replan. Everything here is pure computation on the
robot's pose, scan and simulated time, so it is deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from protocol.messages import Pose, RangeScan


@dataclass(frozen=True)
class MotionLimits:
    """What the base can do and how careful to be."""

    max_v: float = 0.5
    max_w: float = 1.5
    max_acc: float = 0.5
    radius: float = 0.25
    #: Extra distance kept to anything the scan sees.
    clearance: float = 0.15
    lookahead: float = 0.8
    goal_tolerance: float = 0.3
    #: Time horizon over which a candidate (v, w) must stay collision-free.
    horizon_s: float = 1.5
    stuck_after_s: float = 6.0
    backoff_s: float = 1.5
    #: Something this close to the robot's surface is coming at it: move away (people and carts
    #: do not avoid robots, so standing still is not safe).
    escape_gap: float = 0.1
    escape_v: float = 0.3
    #: Small things (people, carts, robots) may move: keep this much more away from them.
    dynamic_margin: float = 0.35
    #: A scan segment shorter than this is a small thing, not a wall.
    small_blob_m: float = 0.9


def wrap(angle: float) -> float:
    """Angle wrapped into (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def carrot(
    path: list[tuple[float, float]], index: int, x: float, y: float, lookahead: float
) -> tuple[int, float, float]:
    """The first path point at least ``lookahead`` away, searching forward from ``index``.

    Returns the new index (waypoints already passed are skipped) and the carrot.
    """
    while index < len(path) - 1 and math.dist((x, y), path[index]) < lookahead:
        index += 1
    return index, path[index][0], path[index][1]


def pure_pursuit(pose: Pose, target: tuple[float, float], limits: MotionLimits) -> tuple[float, float]:
    """The (v, w) wish that curves towards ``target``; slows down to turn on the spot when facing away."""
    dx, dy = target[0] - pose.x, target[1] - pose.y
    distance = math.hypot(dx, dy)
    heading_error = wrap(math.atan2(dy, dx) - pose.theta)
    if abs(heading_error) > math.pi / 3:
        return 0.0, math.copysign(limits.max_w, heading_error)
    v = min(limits.max_v, distance) * math.cos(heading_error)
    curvature = 2.0 * math.sin(heading_error) / max(distance, 1e-6)
    w = max(-limits.max_w, min(limits.max_w, v * curvature + 1.5 * heading_error * (v < 0.05)))
    return max(0.0, v), w


def scan_points(scan: RangeScan) -> np.ndarray:
    """Obstacle points in the robot frame (N x 2) for rays that hit something."""
    ranges = np.asarray(scan.ranges, dtype=float)
    if ranges.size == 0:
        return np.zeros((0, 2))
    angles = scan.angle_min + scan.angle_increment * np.arange(ranges.size)
    hit = ranges < scan.range_max * 0.999
    return np.column_stack((ranges[hit] * np.cos(angles[hit]), ranges[hit] * np.sin(angles[hit])))


def small_blobs(scan: RangeScan, small_blob_m: float = 0.9, jump_m: float = 0.3) -> np.ndarray:
    """For each hit ray (in ``scan_points`` order), whether it belongs to a short scan segment.

    Consecutive hit rays whose ranges differ by less than ``jump_m`` form a segment; a segment whose
    ends are closer than ``small_blob_m`` is something small that may move, not a wall.
    """
    ranges = np.asarray(scan.ranges, dtype=float)
    if ranges.size == 0:
        return np.zeros(0, dtype=bool)
    angles = scan.angle_min + scan.angle_increment * np.arange(ranges.size)
    hit = ranges < scan.range_max * 0.999
    xs, ys = ranges * np.cos(angles), ranges * np.sin(angles)
    small = np.zeros(ranges.size, dtype=bool)
    start = None
    for i in range(ranges.size + 1):
        joined = i < ranges.size and hit[i] and start is not None and abs(ranges[i] - ranges[i - 1]) < jump_m
        if start is not None and not joined:
            if math.hypot(xs[i - 1] - xs[start], ys[i - 1] - ys[start]) < small_blob_m:
                small[start:i] = True
            start = None
        if i < ranges.size and hit[i] and start is None:
            start = i
    return small[hit]


def _trajectory(v: float, w: float, horizon: float, steps: int = 6) -> np.ndarray:
    t = np.linspace(horizon / steps, horizon, steps)
    if abs(w) < 1e-6:
        return np.column_stack((v * t, np.zeros_like(t)))
    return np.column_stack((v / w * np.sin(w * t), v / w * (1 - np.cos(w * t))))


def min_clearance(points: np.ndarray, v: float, w: float, horizon: float, extra: np.ndarray | None = None) -> float:
    """Smallest distance from the arc of (v, w) over ``horizon`` to any scan point (robot frame),
    less ``extra`` metres per point (the margin kept from things that may move)."""
    if points.shape[0] == 0:
        return math.inf
    traj = _trajectory(v, w, horizon)
    d = np.linalg.norm(points[None, :, :] - traj[:, None, :], axis=2)
    if extra is not None:
        d = d - extra[None, :]
    return float(d.min())


def escape(points: np.ndarray, limits: MotionLimits, extra: np.ndarray | None = None) -> tuple[float, float] | None:
    """A straight move away from a point closer than ``radius + escape_gap`` (plus its ``extra``), or None.

    The move (forwards or backwards, whichever leads away) must keep clear of everything else the scan
    sees for the next 0.6 s; if both ways are blocked the robot stays put.
    """
    if points.shape[0] == 0:
        return None
    dist = np.linalg.norm(points, axis=1)
    gap = dist - (extra if extra is not None else 0.0)
    i = int(gap.argmin())
    if gap[i] > limits.radius + limits.escape_gap:
        return None
    near = points[i]
    others = points[np.linalg.norm(points - near, axis=1) > 0.7]
    away = -limits.escape_v if near[0] > 0 else limits.escape_v
    for v in (away, -away):
        # Towards the thing only if it is beside the robot, not ahead or behind.
        if (v > 0) == (near[0] > 0) and abs(near[0]) > 0.5 * dist[i]:
            continue
        if min_clearance(others, v, 0.0, 0.6) > limits.radius + 0.05:
            return v, 0.0
    return 0.0, 0.0


def avoid(
    wish: tuple[float, float],
    current: tuple[float, float],
    points: np.ndarray,
    limits: MotionLimits,
    dt: float,
    extra: np.ndarray | None = None,
) -> tuple[float, float]:
    """The admissible (v, w) nearest the wish whose arc stays ``radius + clearance`` from every point.

    Something very close is escaped from first (``escape``). Candidates are limited by acceleration
    from the current velocity (the dynamic window); if none is safe the robot turns in place towards
    open space, or stops.
    """
    fled = escape(points, limits, extra)
    if fled is not None:
        return fled
    safe = limits.radius + limits.clearance
    if min_clearance(points, wish[0], wish[1], limits.horizon_s, extra) > safe:
        return wish
    dv = limits.max_acc * max(dt, 0.05) * 4
    vs = np.clip(np.linspace(current[0] - dv, current[0] + dv, 7), 0.0, limits.max_v)
    ws = np.linspace(-limits.max_w, limits.max_w, 11)
    best, best_cost = (0.0, 0.0), math.inf
    for v in np.unique(vs):
        for w in ws:
            gap = min_clearance(points, float(v), float(w), limits.horizon_s, extra)
            if gap <= safe:
                continue
            cost = abs(v - wish[0]) / limits.max_v + 0.5 * abs(w - wish[1]) / limits.max_w - 0.2 * min(gap, 2.0)
            if cost < best_cost:
                best, best_cost = (float(v), float(w)), cost
    if best_cost < math.inf:
        return best
    if points.shape[0]:
        # Nothing safe to drive: turn towards the side with more room.
        left = np.sum(points[:, 1] > 0)
        return 0.0, (-1.0 if left > points.shape[0] / 2 else 1.0) * limits.max_w * 0.5
    return 0.0, 0.0


@dataclass
class FollowResult:
    """What the follower wants now: a command, and whether it arrived or needs a replan."""

    v: float
    w: float
    arrived: bool = False
    replan: bool = False


@dataclass
class PathFollower:
    """Follows one path; tracks progress in simulated time to detect deadlock."""

    path: list[tuple[float, float]]
    limits: MotionLimits = field(default_factory=MotionLimits)
    index: int = 0
    _progress_pos: tuple[float, float] | None = None
    _progress_t: float = 0.0
    _backoff_until: float | None = None

    def step(
        self,
        pose: Pose,
        velocity: tuple[float, float],
        scan: RangeScan,
        t: float,
        dt: float,
        on_map: Callable[[Pose, np.ndarray], np.ndarray] | None = None,
    ) -> FollowResult:
        """One control step. ``on_map(pose, points)`` tells which scan points (robot frame) are the static
        map; only the other small things get the extra ``dynamic_margin``."""
        goal = self.path[-1]
        remaining = math.dist((pose.x, pose.y), goal)
        if remaining <= self.limits.goal_tolerance:
            return FollowResult(0.0, 0.0, arrived=True)
        if self._backoff_until is not None:
            if t < self._backoff_until:
                return FollowResult(-0.1, 0.0)
            self._backoff_until, self._progress_pos = None, None
            return FollowResult(0.0, 0.0, replan=True)
        self._track_progress(pose, t)
        if t - self._progress_t > self.limits.stuck_after_s:
            self._backoff_until = t + self.limits.backoff_s
            return FollowResult(-0.1, 0.0)
        self.index, cx, cy = carrot(self.path, self.index, pose.x, pose.y, self.limits.lookahead)
        wish = pure_pursuit(pose, (cx, cy), self.limits)
        points = scan_points(scan)
        small = small_blobs(scan, self.limits.small_blob_m)
        if on_map is not None and points.shape[0]:
            small &= ~on_map(pose, points)
        v, w = avoid(wish, velocity, points, self.limits, dt, small * self.limits.dynamic_margin)
        return FollowResult(v, w)

    def _track_progress(self, pose: Pose, t: float) -> None:
        # Progress means moving somewhere, not nearing the goal: a detour may lead away from it.
        if self._progress_pos is None or math.dist(self._progress_pos, (pose.x, pose.y)) > 0.15:
            self._progress_pos, self._progress_t = (pose.x, pose.y), t
