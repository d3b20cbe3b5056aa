"""Tracking things that move (people, carts, robots) from the range scan, in the world frame.

Scan hits that are not on the static map are grouped into clusters along the scan (neighbouring rays,
points close together); a small cluster is a thing: its centre is the circle of the assumed radius
through its hits (the scan sees a circle's near side). Things are associated with the
tracks of the last steps by nearest neighbour (gated) and filtered with an alpha-beta filter, which
gives each track a velocity. Time is the simulated time given to ``update``, so tracking is
deterministic. Large clusters (unmapped walls, crowds) are not tracked: they stay plain scan points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from protocol.messages import Pose


@dataclass
class Track:
    """One moving (or not yet known to move) thing in the world frame."""

    id: int
    x: float
    y: float
    radius: float
    t: float
    vx: float = 0.0
    vy: float = 0.0
    hits: int = 1

    def at(self, t: float) -> tuple[float, float]:
        """Where it will be at time ``t`` if it keeps its velocity."""
        return self.x + self.vx * (t - self.t), self.y + self.vy * (t - self.t)


@dataclass
class Cluster:
    """A small group of scan hits: centre (world frame), radius, and the hit indices."""

    x: float
    y: float
    radius: float
    members: np.ndarray


def clusters(
    rays: np.ndarray, points: np.ndarray, n_rays: int, *, join_m: float = 0.35, small_m: float = 0.9
) -> list[np.ndarray]:
    """Groups of hit indices (into ``points``, robot frame) that are neighbours along the scan.

    ``rays`` holds each hit's ray index (increasing). A new group starts where rays skip one or points are
    more than ``join_m`` apart; with a full-circle scan the last group joins the first if they touch.
    Groups wider than ``small_m`` are left out.
    """
    if points.shape[0] == 0:
        return []
    step = np.diff(points, axis=0)
    gaps = np.sqrt((step * step).sum(axis=1))
    breaks = np.flatnonzero((np.diff(rays) > 1) | (gaps > join_m)) + 1
    groups = np.split(np.arange(points.shape[0]), breaks)
    if len(groups) > 1 and rays[0] == 0 and rays[-1] == n_rays - 1 and np.linalg.norm(points[0] - points[-1]) <= join_m:
        groups = [np.concatenate((groups[-1], groups[0])), *groups[1:-1]]
    out = []
    for g in groups:
        span = points[g].max(axis=0) - points[g].min(axis=0)
        if math.hypot(span[0], span[1]) <= small_m:
            out.append(g)
    return out


def fit_circle(points: np.ndarray, start: np.ndarray, radius: float, iterations: int = 3) -> np.ndarray:
    """The centre of a circle of ``radius`` through ``points``, refined from ``start`` by damped Gauss-Newton.

    Hits lie exactly on the thing's outline, so fitting beats any mean of them: the mean shifts by several
    centimetres as rays come and go over the outline, and that noise would swamp the velocity.
    """
    cx, cy = float(start[0]), float(start[1])
    if points.shape[0] < 2:
        return np.asarray((cx, cy))
    px, py = points[:, 0], points[:, 1]
    for _ in range(iterations):
        dx, dy = px - cx, py - cy
        n = np.maximum(np.sqrt(dx * dx + dy * dy), 1e-9)
        jx, jy, res = -dx / n, -dy / n, n - radius
        # The 2 x 2 normal equations, damped, solved in closed form (cheaper than a linalg call).
        a, b, d = float(jx @ jx) + 1e-3, float(jx @ jy), float(jy @ jy) + 1e-3
        gx, gy = -float(jx @ res), -float(jy @ res)
        det = a * d - b * b
        cx, cy = cx + (d * gx - b * gy) / det, cy + (a * gy - b * gx) / det
    return np.asarray((cx, cy))


@dataclass
class Tracker:
    """Nearest-neighbour tracks of small unmapped things, with velocities from an alpha-beta filter."""

    #: Radius assumed for a thing whose visible arc is narrower (people and carts are 0.3 m).
    assumed_radius: float = 0.3
    #: How far a thing may be from where its track predicted it and still be that track.
    gate_m: float = 0.7
    #: A track not seen for this long is dropped (kept until then: the thing may be hidden behind another).
    keep_s: float = 0.6
    alpha: float = 0.5
    beta: float = 0.25
    #: Nothing here moves faster than this (people, carts and robots top out at 0.5 m/s).
    max_speed: float = 1.0
    join_m: float = 0.35
    small_m: float = 0.9
    tracks: list[Track] = field(default_factory=list)
    _next_id: int = 0
    #: The last scan clustered (pose and hits) and its clusters: a scan that did not change is not clustered again.
    _seen: tuple | None = None
    _found: list[Cluster] = field(default_factory=list)

    def observe(self, pose: Pose, rays: np.ndarray, points: np.ndarray, n_rays: int) -> list[Cluster]:
        """Clusters of these unmapped hits (robot frame, ray order) with centres in the world frame."""
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        found = []
        for g in clusters(rays, points, n_rays, join_m=self.join_m, small_m=self.small_m):
            p = points[g]
            ranges = np.sqrt((p * p).sum(axis=1))
            mean = p.mean(axis=0)
            bearing = mean / max(math.hypot(mean[0], mean[1]), 1e-9)
            span = p.max(axis=0) - p.min(axis=0)
            width = math.hypot(span[0], span[1])
            radius = max(self.assumed_radius, width / 2)
            cx, cy = fit_circle(p, bearing * (float(ranges.min()) + radius), radius)
            found.append(Cluster(pose.x + c * cx - s * cy, pose.y + s * cx + c * cy, radius, g))
        return found

    def update(self, pose: Pose, rays: np.ndarray, points: np.ndarray, n_rays: int, t: float) -> list[Cluster]:
        """Fold this scan's unmapped hits into the tracks at simulated time ``t``; returns the clusters,
        each tagged (in ``self.tracks`` order) by ``assigned``."""
        key = (pose.x, pose.y, pose.theta, n_rays, rays.tobytes(), points.tobytes())
        if key != self._seen:  # an unchanged scan from an unchanged pose has the clusters it had
            self._seen, self._found = key, self.observe(pose, rays, points, n_rays)
        found = self._found
        self.tracks = [tr for tr in self.tracks if t - tr.t <= self.keep_s]
        pairs = []
        for j, cl in enumerate(found):
            for i, tr in enumerate(self.tracks):
                px, py = tr.at(t)
                d = math.hypot(cl.x - px, cl.y - py)
                if d <= self.gate_m:
                    pairs.append((d, i, j))
        pairs.sort()
        used_t, used_c = set(), set()
        for _, i, j in pairs:  # greedy nearest neighbour: closest pairs first
            if i in used_t or j in used_c:
                continue
            used_t.add(i)
            used_c.add(j)
            self._correct(self.tracks[i], found[j], t)
        for j, cl in enumerate(found):
            if j not in used_c:
                self.tracks.append(Track(self._next_id, cl.x, cl.y, cl.radius, t))
                self._next_id += 1
        return found

    def _correct(self, tr: Track, cl: Cluster, t: float) -> None:
        dt = t - tr.t
        if dt <= 1e-9:
            return
        px, py = tr.at(t)
        rx, ry = cl.x - px, cl.y - py
        tr.x, tr.y = px + self.alpha * rx, py + self.alpha * ry
        tr.vx += self.beta * rx / dt
        tr.vy += self.beta * ry / dt
        speed = math.hypot(tr.vx, tr.vy)
        if speed > self.max_speed:
            tr.vx, tr.vy = tr.vx * self.max_speed / speed, tr.vy * self.max_speed / speed
        tr.radius = 0.7 * tr.radius + 0.3 * cl.radius
        tr.t, tr.hits = t, tr.hits + 1
