"""A leg's CID inputs (d, np) from a walk down a distance field, without string pulling every cell.

Bids read the leg to every announced task's start off one field from the robot's own position, so the
per-bid cost is the walk plus this: a *cone pass* keeps, from each anchor, the farthest point such that
one straight line from the anchor passes within ``tol`` cells of every path point up to it (an O(n)
sweep of angle intervals, in numpy per anchor), then an exact line-of-sight pass (``segment_clear``)
merges consecutive anchors that see each other. On the ``paper`` map (180 pairs) the result against
``Planner.estimate``'s string pulling of the same cells: d +0.85 % mean (-0.2 % .. +3.0 %, p5..p95), np
equal for 53 % of legs and within one segment for 94 %, at about a fifth of the cost (a few line-of-sight
checks instead of dozens).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .smooth import segment_clear

Point = tuple[float, float]
#: How far (cells) a simplified segment may pass from the grid path it replaces.
TOLERANCE = 1.0


def cone_anchors(pts: np.ndarray, tol: float = TOLERANCE) -> list[int]:
    """Indices of the points kept: each the last one a straight line from the previous keeps within ``tol``."""
    n = len(pts)
    out, i = [0], 0
    while i < n - 1:
        v = pts[i + 1 :] - pts[i]
        r = np.hypot(v[:, 0], v[:, 1])
        th = np.arctan2(v[:, 1], v[:, 0])
        th = (th - th[0] + math.pi) % (2 * math.pi) - math.pi  # relative to the first step: no wrap-around
        half = np.arcsin(np.minimum(1.0, tol / np.maximum(r, tol)))
        lo = np.maximum.accumulate(th - half)
        hi = np.minimum.accumulate(th + half)
        broken = np.flatnonzero(lo > hi)
        i += int(broken[0]) if broken.size else n - 1 - i
        out.append(i)
    return out


def merge_visible(free: np.ndarray, pts: list[Point]) -> list[Point]:
    """Drop an anchor whenever the one before it sees the one after it (exact, conservative check)."""
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = i + 1
        while j + 1 < len(pts) and segment_clear(free, pts[i], pts[j + 1]):
            j += 1
        out.append(pts[j])
        i = j
    return out


def leg_of(free: np.ndarray, pts: list[Point], tol: float = TOLERANCE) -> tuple[float, int]:
    """(length, segments) of the simplified path through ``pts`` (cell units, consecutive points adjacent)."""
    if len(pts) < 2:
        return 0.0, 0
    arr = np.asarray(pts, dtype=float)
    kept = merge_visible(free, [pts[k] for k in cone_anchors(arr, tol)])
    return sum(math.dist(a, b) for a, b in itertools.pairwise(kept)), len(kept) - 1
