"""The task's own legs (``TaskLegs``), computed once per task by its station on the static map.

A bid chains three CID evaluations (seed 3.3.4): robot to the task's start, start to goal, goal to the
nearest station. The last two are the same for every robot and every round, so the station computes them
once, when it first announces the task, and sends them with the announcement; each robot then plans only
its own leg to the start (``robot_agent.planning.Planner.leg_from``).

Why this module copies the robot's rules instead of sharing them: the floors let ``station`` import only
``protocol``, and ``protocol`` holds the vocabulary (what the messages say), not how to search a grid, so
the geometry has no place that both the station and ``robot_agent.planning`` may import (a fourth shared
package would be a new floor). What is copied, and from where:

- the map at 0.1 m, a coarse cell blocked if any fine cell it overlaps is, unknown blocked
  (``_resampled``; ``planning.grid.GridMap.resampled``);
- obstacles grown by ``protocol.messages.DEFAULT_PLAN_INFLATION_M`` centre to centre (``_inflate``, by disk
  shifts; ``planning.inflate.inflate``, by row runs);
- a start or goal in the grown band snapped to the nearest free cell within 1 m (``_snap``;
  ``Planner._snap``);
- 8-connected shortest paths, steps 1 and sqrt 2, no corner cutting, from a bucket Dijkstra
  (``_field``; ``planning.search.SearchGrid._sweep``), here without the robot's bit-packed moves;
- a path's d and np: a cone pass within one cell of the grid path, then exact line-of-sight merges
  (``_cone_anchors``, ``_merge_visible``, ``_clear``; ``planning.legs`` and ``planning.smooth.segment_clear``).

``tests/station/test_legs.py`` holds the two to within a few per cent of each other on the same map, so a
change to either side that the other does not follow fails there.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from protocol.messages import DEFAULT_PLAN_INFLATION_M, OccupancyGrid, PathLeg, TaskHeader, TaskLegs

SQRT2 = math.sqrt(2.0)
_MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))
#: Cells kept from a grid path: a straight line from each anchor stays this close (cells) to it.
TOLERANCE = 1.0
SNAP_M = 1.0


class LegPlanner:
    """``legs(header)``: a task's TaskLegs on one map (cached by task id); the station field once per map."""

    def __init__(self, grid: OccupancyGrid, inflation_m: float = DEFAULT_PLAN_INFLATION_M) -> None:
        info = grid.info
        occ = np.frombuffer(grid.data, dtype=np.int8).reshape(info.height, info.width)
        self.res = max(info.resolution, 0.1)
        blocked = _resampled((occ >= 50) | (occ < 0), info.resolution, self.res)
        self.origin = (info.origin.x, info.origin.y)
        self.inflation = inflation_m
        blocked = _inflate(blocked, inflation_m / self.res)
        self.h, self.w = blocked.shape
        pad = np.zeros((self.h + 2, self.w + 2), dtype=bool)
        pad[1:-1, 1:-1] = ~blocked
        self.free2d = pad[1:-1, 1:-1]
        self.free = pad.ravel()
        W = self.w + 2
        self.offsets = np.array([dr * W + dc for dr, dc in _MOVES])
        self.costs = np.array([1.0 if 0 in m else SQRT2 for m in _MOVES])
        ok = np.zeros((self.free.size, 8), dtype=bool)
        inner = np.arange(W + 1, self.free.size - W - 1)
        for k, (dr, dc) in enumerate(_MOVES):
            allowed = self.free[inner] & self.free[inner + self.offsets[k]]
            if dr and dc:  # no corner cutting
                allowed &= self.free[inner + dr * W] & self.free[inner + dc]
            ok[inner, k] = allowed
        self.ok = ok
        self.stations = [(s.id, (s.pose.x, s.pose.y)) for s in grid.stations]
        self._home: list[tuple[str, int, np.ndarray]] | None = None
        self._cache: dict[str, TaskLegs] = {}

    def legs(self, header: TaskHeader) -> TaskLegs:
        """Start to goal and goal to the nearest station of ``header`` (None where there is no path)."""
        if header.id not in self._cache:
            start, goal = (header.start.x, header.start.y), (header.goal.x, header.goal.y)
            task = self.leg(start, goal)
            home = self.home(goal)
            self._cache[header.id] = TaskLegs(
                task=task,
                home=None if home is None else home[1],
                station="" if home is None else home[0],
                inflation_m=self.inflation,
                resolution_m=self.res,
            )
        return self._cache[header.id]

    def leg(self, a: tuple[float, float], b: tuple[float, float]) -> PathLeg | None:
        sa, sb = self._snap(a), self._snap(b)
        if sa is None or sb is None:
            return None
        dist = self._field([sb], stop=sa)
        if not math.isfinite(dist[sa]):
            return None
        return self._leg_of(self._walk(dist, sa, towards=sb), a, b)

    def home(self, p: tuple[float, float]) -> tuple[str, PathLeg] | None:
        """The nearest station by path from ``p``, and the leg there (one field per station, once per map)."""
        if self._home is None:
            self._home = []
            for sid, pos in self.stations:
                c = self._snap(pos)
                if c is not None:
                    self._home.append((sid, c, self._field([c])))
        s = self._snap(p)
        if s is None:
            return None
        reach = [(float(dist[s]), k) for k, (_sid, _c, dist) in enumerate(self._home) if math.isfinite(dist[s])]
        if not reach:
            return None
        sid, cell, dist = self._home[min(reach)[1]]
        return sid, self._leg_of(self._walk(dist, s, towards=cell), p, dict(self.stations)[sid])

    # -- internals --------------------------------------------------------------------------------

    def _index(self, p: tuple[float, float]) -> tuple[int, int]:
        return math.floor((p[1] - self.origin[1]) / self.res), math.floor((p[0] - self.origin[0]) / self.res)

    def _snap(self, p: tuple[float, float]) -> int | None:
        r, c = self._index(p)
        if not (0 <= r < self.h and 0 <= c < self.w):
            return None
        W = self.w + 2
        if self.free2d[r, c]:
            return (r + 1) * W + c + 1
        k = math.ceil(SNAP_M / self.res)
        r0, c0 = max(r - k, 0), max(c - k, 0)
        rr, cc = np.nonzero(self.free2d[r0 : r + k + 1, c0 : c + k + 1])
        if rr.size == 0:
            return None
        d2 = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
        j = int(d2.argmin())
        if d2[j] > k * k:
            return None
        return (int(rr[j]) + r0 + 1) * W + int(cc[j]) + c0 + 1

    def _field(self, sources: list[int], stop: int | None = None) -> np.ndarray:
        """Distances (cells) from the nearest of ``sources`` (flat padded indices): a bucket Dijkstra.

        Bucket k holds the cells whose distance lies in [k, k+1); every step costs at least 1, so they are
        final when bucket k comes up, and each is expanded once, in one set of numpy calls per bucket.
        With ``stop`` the sweep ends once that cell is final (the walk from it only needs cells nearer)."""
        dist = np.full(self.free.size, np.inf)
        src = np.array(sources, dtype=np.int64)
        dist[src] = 0.0
        done = np.zeros(self.free.size, dtype=bool)
        tag = np.zeros(self.free.size, dtype=np.int64)
        buckets: dict[int, list[np.ndarray]] = {0: [src]}
        band = 0
        while buckets:
            parts = buckets.pop(band, None)
            band += 1
            if parts is None:
                continue
            cur = np.concatenate(parts)
            cur = cur[~done[cur]]
            if cur.size > 1:  # one entry per cell
                order = np.arange(cur.size)
                tag[cur] = order
                cur = cur[tag[cur] == order]
            done[cur] = True
            if stop is not None and done[stop]:
                break
            nb = cur[:, None] + self.offsets
            cost = dist[cur][:, None] + self.costs
            better = self.ok[cur] & (cost < dist[nb])
            nb, cost = nb[better], cost[better]
            np.minimum.at(dist, nb, cost)
            nb = nb[~done[nb]]
            far = dist[nb] >= band + 1  # steps cost at most sqrt 2: buckets band and band + 1 only
            for b, sel in ((band, ~far), (band + 1, far)):
                if sel.any():
                    buckets.setdefault(b, []).append(nb[sel])
        return dist

    def _walk(self, dist: np.ndarray, i: int, towards: int | None = None) -> list[int]:
        """Cells from ``i`` down the field to a source; of tied parents the one best aligned with the line
        to ``towards`` (the source), so the walk hugs the line of sight as the robot's fields do."""
        W = self.w + 2
        unit = self.costs[:, None] ** -1 * np.array([[dc, dr] for dr, dc in _MOVES])
        out = [i]
        while dist[i] > 0:
            nb = i + self.offsets
            via = np.where(self.ok[i], dist[nb] + self.costs, np.inf)
            tied = np.flatnonzero(via <= via.min() + 1e-9)
            k = int(tied[0])
            if towards is not None and tied.size > 1:
                to = np.array([towards % W - i % W, towards // W - i // W], dtype=float)
                k = int(tied[int(np.argmax(unit[tied] @ to))])
            i = int(nb[k])
            out.append(i)
        return out

    def _leg_of(self, cells: list[int], a, b) -> PathLeg:
        W = self.w + 2
        pts = [((i % W) - 1 + 0.5, (i // W) - 1 + 0.5) for i in cells]
        ox, oy = self.origin
        pts[0] = ((a[0] - ox) / self.res, (a[1] - oy) / self.res)
        end = ((b[0] - ox) / self.res, (b[1] - oy) / self.res)
        if len(pts) == 1:
            pts.append(end)
        pts[-1] = end
        kept = _merge_visible(self.free2d, [pts[k] for k in _cone_anchors(np.asarray(pts))])
        d = sum(math.dist(p, q) for p, q in itertools.pairwise(kept))
        return PathLeg(d=d * self.res, np=len(kept) - 1)


def _cone_anchors(pts: np.ndarray, tol: float = TOLERANCE) -> list[int]:
    """Each kept point is the last one a straight line from the one before keeps within ``tol`` cells."""
    n = len(pts)
    out, i = [0], 0
    while i < n - 1:
        v = pts[i + 1 :] - pts[i]
        r = np.hypot(v[:, 0], v[:, 1])
        th = np.arctan2(v[:, 1], v[:, 0])
        th = (th - th[0] + math.pi) % (2 * math.pi) - math.pi
        half = np.arcsin(np.minimum(1.0, tol / np.maximum(r, tol)))
        broken = np.flatnonzero(np.maximum.accumulate(th - half) > np.minimum.accumulate(th + half))
        i += int(broken[0]) if broken.size else n - 1 - i
        out.append(i)
    return out


def _merge_visible(free: np.ndarray, pts: list) -> list:
    out, i = [pts[0]], 0
    while i < len(pts) - 1:
        j = i + 1
        while j + 1 < len(pts) and _clear(free, pts[i], pts[j + 1]):
            j += 1
        out.append(pts[j])
        i = j
    return out


def _clear(free: np.ndarray, p0, p1) -> bool:
    """Every cell the segment touches (corners included) is free; points in cell units."""
    (x0, y0), (x1, y1) = p0, p1
    dx, dy = x1 - x0, y1 - y0
    ts = [np.array([0.0, 1.0])]
    for a0, da in ((x0, dx), (y0, dy)):
        if abs(da) > 1e-12:
            lo, hi = sorted((a0, a0 + da))
            ts.append((np.arange(np.floor(lo) + 1.0, np.ceil(hi)) - a0) / da)
    t = np.sort(np.concatenate(ts))
    t = np.concatenate([t, (t[:-1] + t[1:]) * 0.5])
    x, y = x0 + t * dx, y0 + t * dy
    h, w = free.shape
    for ex in (-1e-7, 1e-7):
        for ey in (-1e-7, 1e-7):
            c = np.floor(x + ex).astype(np.int64)
            r = np.floor(y + ey).astype(np.int64)
            if c.min() < 0 or r.min() < 0 or c.max() >= w or r.max() >= h or not free[r, c].all():
                return False
    return True


def _resampled(blocked: np.ndarray, fine: float, coarse: float) -> np.ndarray:
    """A coarse cell is blocked if any fine cell it overlaps is."""
    if abs(fine - coarse) < 1e-12:
        return blocked
    out = blocked
    for axis in (0, 1):
        n_in = out.shape[axis]
        n_out = max(1, math.ceil(n_in * fine / coarse - 1e-9))
        edges = np.arange(n_in + 1) * fine
        first = np.minimum(np.floor(edges[:-1] / coarse + 1e-9).astype(np.int64), n_out - 1)
        last = np.minimum(np.ceil(edges[1:] / coarse - 1e-9).astype(np.int64) - 1, n_out - 1)
        shape = (n_out, out.shape[1]) if axis == 0 else (out.shape[0], n_out)
        pooled = np.zeros(shape, dtype=bool)
        for target in (first, last):
            if axis == 0:
                np.logical_or.at(pooled, target, out)
            else:
                np.logical_or.at(pooled.T, target, out.T)
        out = pooled
    return out


def _inflate(blocked: np.ndarray, radius_cells: float) -> np.ndarray:
    """Every cell whose centre lies within ``radius_cells`` of a blocked cell's centre is blocked."""
    r = math.floor(radius_cells + 1e-9)
    h, w = blocked.shape
    pad = np.zeros((h + 2 * r, w + 2 * r), dtype=bool)
    pad[r : r + h, r : r + w] = blocked
    out = np.zeros_like(blocked)
    for dr in range(-r, r + 1):
        for dc in range(-r, r + 1):
            if dr * dr + dc * dc <= radius_cells**2 + 1e-9:
                out |= pad[r + dr : r + dr + h, r + dc : r + dc + w]
    return out
