"""Path following and reactive avoidance: waypoints in, (v, w) velocity commands out.

Pure pursuit steers towards a carrot on the path. Avoidance then checks that wish against what the
range scan sees: static points (the map, and anything too large to be a moving thing) must stay
``radius + clearance`` away from the arc; small unmapped things are tracked (``tracks.py``) and
predicted with their estimated velocity (velocity obstacles). If the wish is not safe, a sampler
rolls out candidate (v, w) pairs, forwards and backwards, with the base's latency and acceleration
limits, and picks the cheapest: far from the wish costs, and so do a short time to collision and
coming close to a moving thing. A thing approaching a standing robot makes standing costly, so it backs
or side-steps away. A robot that makes no progress for a while backs off and asks for a replan.
Everything here is pure computation on the robot's pose, scan and simulated time: deterministic.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from protocol.messages import Pose, RangeScan

from . import crowd
from .neighbours import Neighbour, project
from .tracks import Track, Tracker

log = logging.getLogger("btfleet.robot.motion")

#: The longest a robot gives way to one neighbour before it goes on regardless (then the neighbour
#: or itself is stuck, and the stuck watch's back-off and replan take over).
YIELD_MAX_S = 8.0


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
    #: Surface gap wanted from things that may move (people, carts, robots); closer costs.
    dynamic_margin: float = 0.35
    #: A cluster of unmapped scan hits narrower than this is a thing that may move, not a wall.
    small_blob_m: float = 0.9
    #: How far ahead moving things are predicted (velocity obstacles).
    dynamic_horizon_s: float = 4.0
    #: Time from the scan's stamp until a new command acts (the lockstep lag of two steps plus one).
    latency_s: float = 0.3

    @property
    def plan_margin(self) -> float:
        """How far beyond ``radius`` the planner keeps paths from walls: past ``clearance``, so a robot on
        its path is not already too close (and does not dither between escaping and going on)."""
        return self.clearance + 0.05


def _toward(p: tuple[float, float], limits: MotionLimits) -> tuple[float, float]:
    """The pure-pursuit wish toward ``p`` given in the robot frame."""
    return pure_pursuit(Pose(x=0.0, y=0.0, theta=0.0), p, limits)


def wrap(angle: float) -> float:
    """Angle wrapped into (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def carrot(
    path: list[tuple[float, float]], index: int, x: float, y: float, lookahead: float
) -> tuple[int, float, float]:
    """The pure-pursuit carrot: the point ``lookahead`` further along the path than the robot's
    projection onto it.

    ``index`` is the next waypoint (the segment ``index - 1 -> index`` is being followed); the robot's
    nearest segment among the next few becomes the new one, so passed waypoints are skipped. Steering at
    a point on the path, not at a far waypoint, brings a robot pushed aside (by avoidance) back onto the
    path, which is clear of walls, instead of cutting a corner towards the waypoint.
    """
    n = len(path)
    if n == 1:
        return 0, path[0][0], path[0][1]
    best, proj, best_d = index, path[max(index, 1)], math.inf
    for j in range(max(index, 1), min(max(index, 1) + 4, n)):
        p = project((x, y), path[j - 1], path[j])
        d = math.dist((x, y), p)
        if d <= best_d + 1e-9:
            best, proj, best_d = j, p, d
    # Off the path (pushed aside), rejoin it at a shallow angle rather than head-on at what pushed it.
    left, j, at = lookahead + 2.0 * best_d, best, proj
    while True:
        step = math.dist(at, path[j])
        if step >= left or j == n - 1:
            u = min(1.0, left / step) if step > 1e-9 else 1.0
            return best, at[0] + u * (path[j][0] - at[0]), at[1] + u * (path[j][1] - at[1])
        left -= step
        at, j = path[j], j + 1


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
    return scan_hits(scan)[1]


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

    The move (forwards or backwards, whichever leads away from a point ahead or behind) must keep clear
    of everything else the scan sees for the next 0.6 s, or the robot stays put. A point beside the
    robot gives None: no straight move gets away from it.
    """
    if points.shape[0] == 0:
        return None
    dist = np.linalg.norm(points, axis=1)
    gap = dist - (extra if extra is not None else 0.0)
    i = int(gap.argmin())
    if gap[i] > limits.radius + limits.escape_gap:
        return None
    near = points[i]
    if abs(near[0]) <= 0.5 * dist[i]:
        # Beside the robot: driving straight either way gains nothing; the sampler turns away instead.
        return None
    others = points[np.linalg.norm(points - near, axis=1) > 0.7]
    away = -limits.escape_v if near[0] > 0 else limits.escape_v
    if min_clearance(others, away, 0.0, 0.6) > limits.radius + 0.05:
        return away, 0.0
    return 0.0, 0.0


def scan_hits(scan: RangeScan) -> tuple[np.ndarray, np.ndarray]:
    """Ray indices and robot-frame points (N x 2) of the rays that hit something, in ray order."""
    ranges = np.asarray(scan.ranges, dtype=float)
    rays = np.flatnonzero(ranges < scan.range_max * 0.999)
    angles = scan.angle_min + scan.angle_increment * rays
    r = ranges[rays]
    return rays, np.column_stack((r * np.cos(angles), r * np.sin(angles)))


def movers_in_robot_frame(tracks: list[Track], pose: Pose, t: float, limits: MotionLimits) -> np.ndarray:
    """Tracks as rows (x, y, vx, vy, contact distance) in the robot frame at time ``t``."""
    if not tracks:
        return np.zeros((0, 5))
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    rows = []
    for tr in tracks:
        x, y = tr.at(t)
        dx, dy = x - pose.x, y - pose.y
        rows.append((c * dx + s * dy, -s * dx + c * dy, c * tr.vx + s * tr.vy, -s * tr.vx + c * tr.vy,
                     limits.radius + tr.radius))  # fmt: skip
    return np.asarray(rows)


def rollout(current: tuple[float, float], cands: np.ndarray, limits: MotionLimits, horizon: float, step: float = 0.2):
    """Robot-frame positions (N x K x 2) at times ``step .. horizon`` for each candidate in ``cands``.

    A candidate is (v, w) or (v, w, turn): it stops turning once its heading has changed by ``turn``
    (turn, then drive straight: a side-step, which no single arc reaches in time). The current velocity
    holds for ``latency_s``, then each command is approached within the base's acceleration limits
    (``max_acc``; angular ``max_acc / radius``), as the world's drive does.
    """
    times = np.arange(1, round(horizon / step) + 1) * step
    ramp = np.clip(times - limits.latency_s, 0.0, None)[None, :]
    v0, w0 = current
    dv = cands[:, 0:1] - v0
    dw = cands[:, 1:2] - w0
    v = v0 + np.sign(dv) * np.minimum(np.abs(dv), limits.max_acc * ramp)
    w = w0 + np.sign(dw) * np.minimum(np.abs(dw), limits.max_acc / limits.radius * ramp)
    theta = np.cumsum(w * step, axis=1)
    if cands.shape[1] > 2:
        theta = np.clip(theta, -cands[:, 2:3], cands[:, 2:3])
    mid = theta - np.diff(theta, axis=1, prepend=0.0) / 2
    pos = np.stack((np.cumsum(v * np.cos(mid) * step, axis=1), np.cumsum(v * np.sin(mid) * step, axis=1)), axis=2)
    return times, pos


def static_gaps(pos: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Smallest distance from each candidate's positions (N x K x 2) to any of ``points``."""
    if points.shape[0] == 0:
        return np.full(pos.shape[0], math.inf)
    d = pos[:, :, None, :] - points[None, None, :, :]
    return np.sqrt((d * d).sum(axis=3).min(axis=(1, 2)))


def mover_costs(times: np.ndarray, pos: np.ndarray, movers: np.ndarray, limits: MotionLimits):
    """Danger and closeness of each candidate against the movers' predicted (constant velocity) paths.

    Danger: for the worst mover, whether the robot would touch it and how deep it would overlap it (a
    fraction of the contact distance), weighted up the sooner the contact comes (time to collision).
    Depth, not time alone, counts: a side-step that leaves a graze beats going on to a later full hit.
    Closeness: the time-weighted shortfall of the wanted ``dynamic_margin``, summed over movers.
    """
    n = pos.shape[0]
    if movers.shape[0] == 0:
        return np.zeros(n), np.zeros(n)
    future = movers[None, :, 0:2] + times[:, None, None] * movers[None, :, 2:4]  # K x M x 2
    d = pos[:, :, None, :] - future[None, :, :, :]
    gap = np.sqrt((d * d).sum(axis=3)) - movers[None, None, :, 4]  # N x K x M surface gaps
    hit = gap < 0.05
    first = np.where(hit.any(axis=1), times[hit.argmax(axis=1)], math.inf)  # N x M time to collision
    # Any contact costs; a deeper one more.
    depth = np.where(np.isfinite(first), 0.5 + np.clip(-gap.min(axis=1) / movers[None, :, 4], 0.0, 1.5), 0.0)
    urgency = 0.5 + 0.5 * np.clip(1.0 - first / times[-1], 0.0, 1.0)
    danger = (depth * urgency).max(axis=1)
    weight = np.exp(-times / 1.5)
    short = np.clip(limits.dynamic_margin - gap, 0.0, None) / limits.dynamic_margin
    closeness = (short * weight[None, :, None]).sum(axis=(1, 2)) / weight.sum()
    return danger, closeness


def wish_is_clear(wish, current, points: list, movers: list, limits: MotionLimits, k_static: int) -> bool:
    """Whether the wish's rollout keeps ``radius + clearance`` from every static point over its first
    ``k_static`` steps and ``dynamic_margin`` from every mover: ``rollout``, ``static_gaps`` and
    ``mover_costs`` for the one candidate, in plain floats (same operations, same order, same results;
    numpy's call overhead on arrays this small was most of a robot's step)."""
    step, latency = 0.2, limits.latency_s
    (v0, w0), (v1, w1) = current, wish
    dv, dw = v1 - v0, w1 - w0
    sv, sw = _sign(dv), _sign(dw)
    av, aw, acc_w = abs(dv), abs(dw), limits.max_acc / limits.radius
    theta = x = y = 0.0
    pos = []
    for k in range(1, round(limits.dynamic_horizon_s / step) + 1):
        t = k * step
        ramp = max(t - latency, 0.0)
        v = v0 + sv * min(av, limits.max_acc * ramp)
        w = w0 + sw * min(aw, acc_w * ramp)
        before, theta = theta, theta + w * step
        mid = theta - (theta - before) / 2
        x, y = x + v * math.cos(mid) * step, y + v * math.sin(mid) * step
        pos.append((t, x, y))
    if points:
        nearest = min((x - px) * (x - px) + (y - py) * (y - py) for _, x, y in pos[:k_static] for px, py in points)
        if not math.sqrt(nearest) > limits.radius + limits.clearance:
            return False
    margin = limits.dynamic_margin
    for mx, my, vx, vy, contact in movers:
        for t, x, y in pos:
            dx, dy = x - (mx + t * vx), y - (my + t * vy)
            if math.sqrt(dx * dx + dy * dy) - contact < margin:
                return False
    return True


def _sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0


@functools.lru_cache(maxsize=16)
def side_steps(limits: MotionLimits) -> np.ndarray:
    """Turn-then-drive candidates (v, w, turn): a quarter, half or three-quarter turn either way, then
    forwards or backwards (the same for every call with these limits: built once, read-only)."""
    rows = [
        (v * limits.max_v, side * limits.max_w, turn)
        for v in (1.0, 0.5, -0.6)
        for side in (-1.0, 1.0)
        for turn in (math.pi / 4, math.pi / 2, 3 * math.pi / 4)
    ]
    out = np.asarray(rows)
    out.flags.writeable = False
    return out


def avoid(
    wish: tuple[float, float],
    current: tuple[float, float],
    points: np.ndarray,
    limits: MotionLimits,
    dt: float,
    movers: np.ndarray | None = None,
) -> tuple[float, float]:
    """The (v, w) to drive: the wish if it is safe, else the cheapest sampled candidate.

    ``points`` (robot frame) are static: a candidate's rolled-out path over ``horizon_s`` must stay
    ``radius + clearance`` from them (or at least not get closer than the robot is now). ``movers`` are
    rows (x, y, vx, vy, contact distance) in the robot frame, predicted over ``dynamic_horizon_s``: a
    short time to collision or coming within ``dynamic_margin`` costs. Something static very close is
    escaped from first (``escape``).
    """
    movers = np.zeros((0, 5)) if movers is None else movers
    if movers.shape[0]:
        # Only movers that could meet the robot within the horizon matter.
        closing = (limits.max_v + np.hypot(movers[:, 2], movers[:, 3])) * limits.dynamic_horizon_s
        movers = movers[np.hypot(movers[:, 0], movers[:, 1]) - movers[:, 4] < closing + limits.dynamic_margin]
    safe = limits.radius + limits.clearance
    near = points
    if points.shape[0]:
        # Only points the robot can reach within the horizon matter.
        reach = limits.max_v * (limits.horizon_s + limits.latency_s) + safe + 0.1
        near = points[np.einsum("ij,ij->i", points, points) < reach * reach]
    if near.shape[0] == 0 and movers.shape[0] == 0:
        return wish  # nothing within reach: nothing to escape from, and the wish is safe (the common case)
    fled = escape(points, limits)
    if fled is not None and movers.shape[0] == 0:
        return fled
    points = near
    k_static = round(limits.horizon_s / 0.2)
    if wish_is_clear(wish, current, points.tolist(), movers.tolist(), limits, k_static):
        return wish
    vs = np.sort(np.concatenate((np.linspace(-0.6, 1.0, 7) * limits.max_v, [wish[0]])))
    ws = np.sort(np.concatenate((np.linspace(-limits.max_w, limits.max_w, 9), [wish[1]])))
    arcs = np.stack(np.meshgrid(vs, ws, indexing="ij"), axis=2).reshape(-1, 2)
    cands = np.vstack((np.column_stack((arcs, np.full(len(arcs), math.inf))), side_steps(limits)))
    times, pos = rollout(current, cands, limits, limits.dynamic_horizon_s)
    gaps = static_gaps(pos[:, :k_static], points)
    now_gap = float(np.sqrt((points * points).sum(axis=1)).min()) if points.shape[0] else math.inf
    # Too close already (or carried closer by the latency, whatever is chosen): the candidates that get
    # no closer than the best one does are allowed, so the robot can still turn away.
    ok = (gaps > safe) | (gaps >= min(now_gap, float(gaps.max())) - 0.02)
    if not ok.any():
        if points.shape[0]:
            # Nothing safe to drive: turn towards the side with more room.
            left = np.sum(points[:, 1] > 0)
            return 0.0, (-1.0 if left > points.shape[0] / 2 else 1.0) * limits.max_w * 0.5
        return 0.0, 0.0
    danger, closeness = mover_costs(times, pos, movers, limits)
    cost = (
        np.abs(cands[:, 0] - wish[0]) / limits.max_v
        + 0.5 * np.abs(cands[:, 1] - wish[1]) / limits.max_w
        - 0.2 * np.minimum(gaps, 2.0)
        + 6.0 * danger
        + 4.0 * closeness
    )
    cost[~ok] = math.inf
    best = int(cost.argmin())
    return float(cands[best, 0]), float(cands[best, 1])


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
    #: The driver passes its own so tracks live on across replans.
    tracker: Tracker = field(default_factory=Tracker)
    #: The neighbours near a pose at a time, each with whether it has the right of way (``Driver.crowd``).
    neighbours: Callable[[Pose, float], list[tuple[Neighbour, bool]]] | None = None
    #: This step the robot gives way to a neighbour (it waits; the stuck watch does not count it).
    giving_way: bool = False
    #: Whom it gives way to and since when; neighbours it gave way to for ``YIELD_MAX_S`` are not given way
    #: to again until the time noted (one of the two must be stuck: the stuck watch and the replan take over).
    _yield: tuple[str, float] | None = None
    _no_yield: dict[str, float] = field(default_factory=dict)
    #: This step's carrot (world frame), which keeping right shifts.
    _carrot: tuple[float, float] | None = None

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
        map; the other small clusters are tracked as things that may move."""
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
        self._carrot = (cx, cy)
        wish = pure_pursuit(pose, (cx, cy), self.limits)
        v, w = self.avoidance(pose, velocity, scan, t, dt, wish, on_map)
        if self.giving_way:
            self._progress_t = t  # waiting for a neighbour with the right of way is not being stuck
        return FollowResult(v, w)

    def avoidance(self, pose, velocity, scan, t, dt, wish, on_map=None) -> tuple[float, float]:
        """Split the scan into static points, known neighbours and tracked movers, give way to a neighbour
        with the right of way, pick the command (``avoid``) and cut its speed to what can still stop
        (``crowd.shield``). Nothing seen and no neighbour near: the wish as it is (the common case)."""
        rays, points = scan_hits(scan)
        near = self.neighbours(pose, t) if self.neighbours is not None else []
        self.giving_way = False
        if points.shape[0] == 0 and not near and not self.tracker.tracks:
            return wish
        known, theirs = crowd.known_movers(pose, t, points, near, self.limits.radius)
        static = on_map(pose, points) if on_map is not None and points.shape[0] else np.zeros(len(rays), bool)
        loose = np.flatnonzero(~static & ~theirs)
        moving = theirs.copy()
        if loose.size or self.tracker.tracks:
            for cl in self.tracker.update(pose, rays[loose], points[loose], len(scan.ranges), t):
                moving[loose[cl.members]] = True
        movers = movers_in_robot_frame(self.tracker.tracks, pose, t, self.limits)
        rest = points[~moving]
        aside = self._give_way(pose, t, known, rest, velocity[0]) if known else None
        if aside is not None:
            self.giving_way = True
            wish = (0.0, 0.0) if aside == (0.0, 0.0) else _toward(aside, self.limits)
        elif known and self._carrot is not None and (shift := crowd.keep_right(known, rest)):
            cx, cy = self._carrot
            wish = pure_pursuit(
                pose, (cx + shift * math.sin(pose.theta), cy - shift * math.cos(pose.theta)), self.limits
            )
        every = np.vstack((movers, [k.row for k in known])) if known else movers
        cmd = avoid(wish, velocity, rest, self.limits, dt, every)
        lim = self.limits
        return crowd.shield(cmd, velocity[0], rest, movers, known, lim.radius, lim.max_acc, lim.latency_s)

    def _give_way(
        self, pose: Pose, t: float, known: list, rest: np.ndarray, v_now: float
    ) -> tuple[float, float] | None:
        """Where to wait for a neighbour with the right of way (``crowd.give_way``), for ``YIELD_MAX_S`` at most."""
        known = [k for k in known if self._no_yield.get(k.neighbour.robot, -math.inf) <= t]
        found = crowd.give_way(pose, self.limits.radius, known, rest, v_now) if known else None
        if found is None:
            self._yield = None
            return None
        target, robot = found
        if self._yield is None or self._yield[0] != robot:
            self._yield = (robot, t)
            log.info("giving way to %s at (%.2f, %.2f)", robot, pose.x, pose.y)
        elif t - self._yield[1] > YIELD_MAX_S:
            log.info("gave way to %s for %.0f s: going on", robot, YIELD_MAX_S)
            self._no_yield[robot], self._yield = t + 2 * YIELD_MAX_S, None
            return None
        return target

    def _track_progress(self, pose: Pose, t: float) -> None:
        # Progress means moving somewhere, not nearing the goal: a detour may lead away from it.
        if self._progress_pos is None or math.dist(self._progress_pos, (pose.x, pose.y)) > 0.15:
            self._progress_pos, self._progress_t = (pose.x, pose.y), t
