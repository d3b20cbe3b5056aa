"""Standing robots give way: a robot that stands where a neighbour's announced way leads steps aside.

A robot standing still (idle, queued at its waiting spot, waiting for a dock answer) is no follower: the
right of way at narrow passages (``crowd.give_way``) never runs for it, and a neighbour whose way (or goal)
it stands on can only stop in front of it. ``StandAside`` is that robot's side: each step it stands, it
reads the neighbours' intents (``neighbours.Neighbour``); when one of them, moving or held up, announces a
path that passes within both radii and ``margin_m`` of the robot's spot, ahead of that neighbour, it drives
to a spot beside that path (``spot_beside``: 0.6 to 1.6 m away, its own right side first, clear of every
such path, of what the scan sees, of other neighbours, of the docks' approach and free on the static map
with a straight way there) and stands there, saying so (``RobotIntent.waiting``). Once no neighbour's way
has needed the spot for ``settle_s`` it lets go: the skill that stood there (the recharger at its waiting
spot) drives it back, an idle robot stays where it is. A robot working on a task only steps aside for a
neighbour that outranks it (``Neighbour.outranks``); one with nothing to do, for anyone.

A drive the tree starts elsewhere (a task won, a dock granted) ends the giving way at once; so does
``max_s`` (the neighbour is stuck: its stuck watch and replan take over), after which that neighbour is not
given way to for another ``max_s``. Everything reads the step's pose, scan, intents and simulated time, and
ties go by a fixed order (neighbours by id, spots by distance then side): deterministic.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from protocol.messages import Pose, RangeScan

from . import crowd
from .motion import MotionLimits, avoid, pure_pursuit, scan_points
from .neighbours import Neighbour

log = logging.getLogger("btfleet.robot.yielding")

Point = tuple[float, float]
#: Discs (x, y, radius) a spot must lie outside of (the docks' approach).
Discs = tuple[tuple[float, float, float], ...]

#: Distances and directions (from the robot's heading) to look for a spot at: nearest first, its own right
#: first (a fixed convention, as in ``crowd``), then round.
_RINGS = (0.6, 0.9, 1.2, 1.6)
_SIDES = sorted(
    (i * math.pi / 8 for i in range(16)), key=lambda a: (abs(math.remainder(a + math.pi / 2, 2 * math.pi)), a)
)


@dataclass(frozen=True)
class Ground:
    """What the static map allows: a robot can stand at a point, and drive straight from one point to another."""

    free: Callable[[Point], bool]
    straight: Callable[[Point, Point], bool]


class StandAside:
    """A standing robot's giving way; ``step`` once per clock step, after the tree's tick."""

    def __init__(self, limits: MotionLimits, ground: Ground, *, reach_m: float = 3.5, margin_m: float = 0.2,
                 settle_s: float = 1.0, max_s: float = 20.0, look_s: float = 1.0) -> None:  # fmt: skip
        self.limits = limits
        self.ground = ground
        self.reach_m = reach_m
        self.margin_m = margin_m
        self.settle_s = settle_s
        self.max_s = max_s
        self.look_s = look_s
        #: While giving way: the spot it left, the spot it drives to, since when, and when a neighbour last needed it.
        self.home: Point | None = None
        self.target: Point | None = None
        self.since = 0.0
        self.needed_at = 0.0
        self.robot = ""
        self._looked_at = -math.inf
        #: Neighbours given way to for ``max_s``: not given way to again until the time noted.
        self._not_before: dict[str, float] = {}
        self.times = 0

    @property
    def active(self) -> bool:
        return self.home is not None

    def holds(self, goal: Point) -> bool:
        """Whether a drive to ``goal`` is the way back to the spot it left (it waits until the spot is free)."""
        return self.home is not None and math.dist(goal, self.home) < 0.5

    def step(self, t: float, pose: Pose, velocity: tuple[float, float], scan: RangeScan,
             near: list[tuple[Neighbour, bool]], *, standing: bool, busy: bool,
             keep_out: Discs = ()) -> tuple[float, float] | None:  # fmt: skip
        """The command while giving way, or None (the tree's own command stands).

        ``standing``: the tree's command this step is to stand, and no drive elsewhere runs; ``busy``: the
        robot works on a task (it gives way only to neighbours that outrank it); ``keep_out``: discs a spot
        must lie outside of.
        """
        if not standing:
            self._let_go(t, "driving again")
            return None
        here = (pose.x, pose.y)
        needs = [n for n, first in near if (first or not busy) and self._not_before.get(n.robot, -math.inf) <= t]
        spot = self.home or here
        wanting = [n for n in needs if self._wants(n, spot, t)]
        if self.home is None:
            if not wanting:
                return None
            self.home, self.since, self.robot, self.target = here, t, wanting[0].robot, None
            self.times += 1
            log.info("standing in %s's way at (%.2f, %.2f): stepping aside", self.robot, *here)
        if wanting:
            self.needed_at = t
        elif t - self.needed_at >= self.settle_s:
            self._let_go(t, "the way is clear")
            return None
        if t - self.since > self.max_s:
            self._not_before[self.robot] = t + self.max_s
            self._let_go(t, f"gave way for {self.max_s:.0f} s")
            return None
        return self._drive(t, pose, velocity, scan, near, wanting, keep_out)

    def _drive(self, t, pose, velocity, scan, near, wanting, keep_out) -> tuple[float, float]:
        """Toward a spot beside the ways of the neighbours ``wanting`` it (chosen again when a way now crosses
        it), with the sampler and the shield as a follower drives; standing once there."""
        points = scan_points(scan)
        known, theirs = crowd.known_movers(pose, t, points, near, self.limits.radius)
        rest = points[~theirs]
        here = (pose.x, pose.y)
        ways = [(self._way(n, t), self._clear(n)) for n in wanting]
        crossed = self.target is None or any(_off(self.target, way) < keep for way, keep in ways)
        if crossed and t - self._looked_at >= self.look_s:  # a way now leads over the spot it went to: look again
            self._looked_at = t
            keep = [(way, clear + 0.05) for way, clear in ways]
            found = spot_beside(pose, self.limits.radius, keep, near, t, _world(pose, rest), self.ground, keep_out)
            self.target = found or here  # none: it stands where it is
        if math.dist(here, self.target) <= 0.12:
            return 0.0, 0.0
        wish = pure_pursuit(pose, self.target, self.limits)
        movers = np.asarray([k.row for k in known]).reshape(len(known), 5)
        cmd = avoid(wish, velocity, rest, self.limits, 0.05, movers)
        lim = self.limits
        return crowd.shield(cmd, velocity[0], rest, np.zeros((0, 5)), known, lim.radius, lim.max_acc, lim.latency_s)

    def _let_go(self, t: float, why: str) -> None:
        if self.home is not None:
            log.info("stepped aside for %s: %s", self.robot, why)
        self.home = self.target = None
        self._looked_at = -math.inf

    def _clear(self, n: Neighbour) -> float:
        return self.limits.radius + n.radius + self.margin_m

    def _way(self, n: Neighbour, t: float) -> list[Point]:
        x, y, _, _ = n.at(t)
        return [(x, y), *n.path]

    def _wants(self, n: Neighbour, spot: Point, t: float) -> bool:
        """Whether ``n``'s announced way passes within ``_clear`` of ``spot``, ahead of where it is now."""
        if n.waiting or not n.path:
            return False
        way = self._way(n, t)
        if math.dist(way[0], spot) > self.reach_m:
            return False
        off, along = _nearest(spot, way)
        return off < self._clear(n) and along > 0.05


def spot_beside(pose: Pose, radius: float, ways: list[tuple[list[Point], float]], near: list[tuple[Neighbour, bool]],
                t: float, static: np.ndarray, ground: Ground, keep_out: Discs = ()) -> Point | None:  # fmt: skip
    """The nearest spot (world frame) clear of every way (path, distance to keep) in ``ways``, of ``static``
    points (world frame), of the neighbours, of the ``keep_out`` discs, free on the map with a straight way
    to it; first also clear of the other neighbours' announced paths, then without that. None if none is."""
    here = (pose.x, pose.y)
    others = [(n, _way_of(n, t)) for n, _ in near]
    keep_out = tuple(d for d in keep_out if math.hypot(here[0] - d[0], here[1] - d[1]) >= d[2])  # not one it is in
    for strict in (True, False):
        for dist in _RINGS:
            for a in _SIDES:
                p = (pose.x + dist * math.cos(pose.theta + a), pose.y + dist * math.sin(pose.theta + a))
                if any(_off(p, way) < keep for way, keep in ways):
                    continue
                if any(math.hypot(p[0] - x, p[1] - y) < r + radius for x, y, r in keep_out):
                    continue
                if static.shape[0] and float(np.hypot(static[:, 0] - p[0], static[:, 1] - p[1]).min()) < radius + 0.2:
                    continue
                if any(math.dist(p, way[0]) < n.radius + radius + 0.1 for n, way in others):
                    continue
                if strict and any(len(way) > 1 and _off(p, way) < n.radius + radius + 0.05 for n, way in others):
                    continue
                if ground.free(p) and ground.straight(here, p):
                    return p
    return None


def _way_of(n: Neighbour, t: float) -> list[Point]:
    x, y, _, _ = n.at(t)
    return [(x, y), *(n.path if not n.waiting else [])]


def _world(pose: Pose, points: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return np.column_stack((pose.x + c * points[:, 0] - s * points[:, 1], pose.y + s * points[:, 0] + c * points[:, 1]))


def _off(p: Point, way: list[Point]) -> float:
    return _nearest(p, way)[0]


def _nearest(p: Point, way: list[Point]) -> tuple[float, float]:
    """Distance from ``p`` to the polyline ``way`` and how far along it (from its start) the nearest point lies."""
    if len(way) == 1:
        return math.dist(p, way[0]), 0.0
    best, best_along, walked = math.inf, 0.0, 0.0
    for a, b in itertools.pairwise(way):
        dx, dy = b[0] - a[0], b[1] - a[1]
        length = math.hypot(dx, dy)
        u = 0.0 if length < 1e-9 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (length * length)))
        d = math.hypot(p[0] - a[0] - u * dx, p[1] - a[1] - u * dy)
        if d < best - 1e-9:
            best, best_along = d, walked + u * length
        walked += length
    return best, best_along
