"""Line-of-sight checks and string pulling: turn a staircase of grid cells into a few waypoints.

Coordinates here are in cell units: cell (row, col) covers [col, col+1) x [row, row+1).
The check is conservative: a segment is clear only if every cell it touches, corners
included, is free, so a smoothed path never cuts a corner the grid search would not.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-7


def segment_clear(free: np.ndarray, p0: tuple[float, float], p1: tuple[float, float]) -> bool:
    """True when the segment p0 -> p1 (each (x, y) in cell units) touches only free cells."""
    (x0, y0), (x1, y1) = p0, p1
    dx, dy = x1 - x0, y1 - y0
    ts = [np.array([0.0, 1.0])]
    for a0, da in ((x0, dx), (y0, dy)):
        if abs(da) > 1e-12:
            lo, hi = sorted((a0, a0 + da))
            lines = np.arange(np.floor(lo) + 1.0, np.ceil(hi))
            ts.append((lines - a0) / da)
    # sorted, not np.unique: repeats are harmless here, and np.unique imports numpy.ma (1.2 MB of RSS)
    t = np.sort(np.concatenate(ts))
    t = np.concatenate([t, (t[:-1] + t[1:]) * 0.5])
    x, y = x0 + t * dx, y0 + t * dy
    h, w = free.shape
    for ex in (-_EPS, _EPS):
        for ey in (-_EPS, _EPS):
            c = np.floor(x + ex).astype(np.int64)
            r = np.floor(y + ey).astype(np.int64)
            if c.min() < 0 or r.min() < 0 or c.max() >= w or r.max() >= h:
                return False
            if not free[r, c].all():
                return False
    return True


def string_pull(free: np.ndarray, points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Keep the first point, then repeatedly jump to the farthest later point still in sight.

    ``points`` is a path whose consecutive points are mutually visible (a grid path); the
    result visits a subset of them in order, so it stays collision-free.
    """
    if len(points) <= 2:
        return list(points)
    out = [points[0]]
    i, last = 0, len(points) - 1
    while i < last:
        j = _farthest_visible(free, points, i)
        out.append(points[j])
        i = j
    return out


def _farthest_visible(free: np.ndarray, points: list[tuple[float, float]], i: int) -> int:
    """Galloping then binary search for the farthest visible point after ``i`` (at least i+1)."""
    last = len(points) - 1
    good, step = i + 1, 1
    bad = None
    while True:
        probe = min(i + 1 + step, last)
        if probe <= good:
            break
        if segment_clear(free, points[i], points[probe]):
            good = probe
            if probe == last:
                return last
            step *= 2
        else:
            bad = probe
            break
    if bad is None:
        return good
    while bad - good > 1:
        mid = (good + bad) // 2
        if segment_clear(free, points[i], points[mid]):
            good = mid
        else:
            bad = mid
    return good
