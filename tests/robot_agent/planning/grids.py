"""Grids for the planner tests: random boxes, and an independent collision check of a path."""

from __future__ import annotations

import itertools
import math

import numpy as np


def random_boxes(rng: np.random.Generator, shape: tuple[int, int] = (120, 140), n: int = 25) -> np.ndarray:
    """A grid of ``n`` random boxes (blocked cells), 3 to 24 cells a side."""
    rows, cols = shape
    g = np.zeros(shape, dtype=bool)
    for _ in range(n):
        h, w = rng.integers(3, 25, size=2)
        r, c = rng.integers(0, rows - h), rng.integers(0, cols - w)
        g[r : r + h, c : c + w] = True
    return g


def dense_clear(blocked: np.ndarray, res: float, waypoints, origin=(0.0, 0.0)) -> bool:
    """Independent check: sample every segment every 1/20 cell."""
    h, w = blocked.shape
    for (x0, y0), (x1, y1) in itertools.pairwise(waypoints):
        n = max(int(math.dist((x0, y0), (x1, y1)) / res * 20), 2)
        t = np.linspace(0, 1, n)
        c = np.floor((x0 + t * (x1 - x0) - origin[0]) / res).astype(int)
        r = np.floor((y0 + t * (y1 - y0) - origin[1]) / res).astype(int)
        if c.min() < 0 or r.min() < 0 or c.max() >= w or r.max() >= h or blocked[r, c].any():
            return False
    return True
