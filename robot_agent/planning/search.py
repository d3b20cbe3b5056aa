"""Exact shortest paths on an 8-connected grid, vectorised with numpy.

A textbook A* in Python pops one cell at a time and costs about a second on a 500 x 500 grid.
This search returns the same optimal paths (straight steps cost 1, diagonal steps sqrt 2,
no corner cutting) as a *bidirectional bucket Dijkstra*: because every step costs at least 1,
all cells whose distance lies in [k, k+1) are final together, so each loop iteration settles
a whole band of both fronts with a handful of numpy operations. A cross-map query takes a few
hundred iterations instead of a few hundred thousand heap operations.

Both searches live in one array of 2N cells (forward in [0, N), backward in [N, 2N)) so one
set of numpy calls advances both fronts. The grid is padded with a blocked border so
neighbour indices never leave the array.
"""

from __future__ import annotations

import math

import numpy as np

SQRT2 = math.sqrt(2.0)
#: Straight moves first, then diagonals; costs in cells.
_MOVES = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]
_COSTS = np.array([1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2])


class SearchGrid:
    """Precomputed move table of one free/blocked grid (row 0 at the bottom)."""

    def __init__(self, free: np.ndarray) -> None:
        h, w = free.shape
        self.shape = (h, w)
        self.width = w + 2
        padded = np.zeros((h + 2, w + 2), dtype=bool)
        padded[1:-1, 1:-1] = free
        self.free = padded.ravel()
        self.n = self.free.size
        self.offsets = np.array([dr * self.width + dc for dr, dc in _MOVES], dtype=np.int64)
        self.costs = _COSTS
        # ok[i, k]: the move k from cell i stays on free cells; a diagonal also needs both
        # straight neighbours free (the robot must not cut a corner).
        p = padded
        ok = np.zeros((h + 2, w + 2, 8), dtype=bool)
        inner = p[1:-1, 1:-1]
        for k, (dr, dc) in enumerate(_MOVES):
            dest = p[1 + dr : h + 1 + dr, 1 + dc : w + 1 + dc]
            m = inner & dest
            if dr and dc:
                m = m & p[1 + dr : h + 1 + dr, 1 : w + 1] & p[1 : h + 1, 1 + dc : w + 1 + dc]
            ok[1:-1, 1:-1, k] = m
        self.ok = ok.reshape(self.n, 8)
        self._rows = np.arange(-1.0, h + 1.0)[:, None]
        self._cols = np.arange(-1.0, w + 1.0)[None, :]

    def index(self, row: int, col: int) -> int:
        return (row + 1) * self.width + col + 1

    def cell(self, index: int) -> tuple[int, int]:
        r, c = divmod(int(index), self.width)
        return r - 1, c - 1

    def is_free(self, row: int, col: int) -> bool:
        h, w = self.shape
        return 0 <= row < h and 0 <= col < w and bool(self.free[self.index(row, col)])

    def shortest_path(
        self, start: tuple[int, int], goal: tuple[int, int], *, focus: float = 0.6
    ) -> tuple[float, list[tuple[int, int]]] | None:
        """Length (in cells) and cells of an optimal path, or None when the goal is unreachable.

        ``focus`` (lambda in [0, 1)) steers both fronts towards each other, as A* does: costs are
        reduced by the potential p(v) = lambda * (h(v, goal) - h(start, v)) / 2 (h: octile
        distance, consistent for these moves), which keeps every reduced step >= (1 - lambda)
        times its cost, so bands of width 1 - lambda stay exact. 0 is plain Dijkstra; larger
        values explore a thinner region in more bands.
        """
        if not 0.0 <= focus < 1.0:
            raise ValueError(f"focus must be in [0, 1), got {focus}")
        if not (self.is_free(*start) and self.is_free(*goal)):
            return None
        s, t = self.index(*start), self.index(*goal)
        if s == t:
            return 0.0, [start]
        n = self.n
        width = 1.0 - focus
        pot = self._potential(start, goal, focus)
        dist = np.full(2 * n, np.inf)
        parent = np.empty(2 * n, dtype=np.int32)  # only read along settled paths
        settled = np.zeros(2 * n, dtype=bool)
        tag = np.empty(2 * n, dtype=np.int32)
        dist[s] = 0.0
        dist[n + t] = 0.0
        open_ = np.array([s, n + t], dtype=np.int64)
        best, meet, band = math.inf, -1, 0
        # Reduced distances: forward d + p(v) - p(s), backward d - p(v) + p(t); a meeting cell's
        # two reduced distances sum to its true length minus lambda * h(start, goal).
        while open_.size and 2 * band * width < best:
            sel = dist[open_] < (band + 1) * width
            cur = open_[sel]
            open_ = open_[~sel]
            cur = cur[~settled[cur]]
            if cur.size:
                ar = np.arange(cur.size, dtype=np.int32)
                tag[cur] = ar
                cur = cur[tag[cur] == ar]  # a cell may have been queued more than once: keep one
                settled[cur] = True
                back = cur >= n
                cell = cur - n * back  # the same grid cell for both fronts
                sign = 1.0 - 2.0 * back  # the backward potential is the forward one negated
                # Neighbours of blocked moves stay inside the padded array, so test them all at once.
                nb = cur[:, None] + self.offsets
                cost = (
                    (dist[cur] - sign * pot[cell])[:, None]
                    + self.costs
                    + sign[:, None] * pot[cell[:, None] + self.offsets]
                )
                keep = self.ok[cell] & (cost < dist[nb])
                nb, cost = nb[keep], cost[keep]
                if nb.size:
                    src = np.repeat(cur, 8)[keep.ravel()]
                    np.minimum.at(dist, nb, cost)
                    now = dist[nb]
                    won = now == cost
                    parent[nb[won]] = src[won]
                    other = nb + n
                    other[other >= 2 * n] -= 2 * n
                    total = now + dist[other]
                    j = int(total.argmin())
                    if total[j] < best:
                        best, meet = float(total[j]), int(nb[j])
                    open_ = np.concatenate([open_, nb])
            band += 1
            if best == math.inf and open_.size and (open_.min() >= n or open_.max() < n):
                return None  # one front has run out of cells without meeting the other
        if meet < 0:
            return None
        m = meet if meet < n else meet - n
        forward = _follow(parent, m, s, 0)
        backward = _follow(parent, m + n, n + t, n)
        cells = [self.cell(i) for i in reversed(forward)] + [self.cell(i) for i in backward[1:]]
        return best + focus * _octile(*start, *goal), cells

    def _potential(self, start: tuple[int, int], goal: tuple[int, int], focus: float) -> np.ndarray:
        """The forward potential of every cell (the backward one is its negation)."""
        pot = np.zeros((self.shape[0] + 2, self.width))
        if focus == 0.0:
            return pot.reshape(-1)
        half = 0.5 * focus
        for (r, c), sign in ((goal, half), (start, -half)):
            dr = np.abs(self._rows - r)
            dc = np.abs(self._cols - c)
            # octile = |dr| + |dc| + (sqrt2 - 2) min(|dr|, |dc|)
            pot += (sign * (SQRT2 - 2.0)) * np.minimum(dr, dc)
            pot += sign * dr
            pot += sign * dc
        return pot.reshape(-1)

    def distance_field(self, source: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Distances (cells) from ``source`` to every cell, and each cell's parent towards it.

        Both are flat arrays over the padded grid; unreachable cells read inf and -1.
        """
        n = self.n
        dist = np.full(n, np.inf)
        parent = np.full(n, -1, dtype=np.int32)
        if not self.is_free(*source):
            return dist, parent
        settled = np.zeros(n, dtype=bool)
        tag = np.empty(n, dtype=np.int32)
        s = self.index(*source)
        dist[s] = 0.0
        open_ = np.array([s], dtype=np.int64)
        ok = self.ok
        band = 0
        while open_.size:
            sel = dist[open_] < band + 1
            cur = open_[sel]
            open_ = open_[~sel]
            cur = cur[~settled[cur]]
            if cur.size:
                ar = np.arange(cur.size, dtype=np.int32)
                tag[cur] = ar
                cur = cur[tag[cur] == ar]
                settled[cur] = True
                nb = cur[:, None] + self.offsets
                cost = dist[cur][:, None] + self.costs
                keep = ok[cur] & (cost < dist[nb])
                nb, cost = nb[keep], cost[keep]
                if nb.size:
                    src = np.repeat(cur, 8)[keep.ravel()]
                    np.minimum.at(dist, nb, cost)
                    won = dist[nb] == cost
                    parent[nb[won]] = src[won]
                    open_ = np.concatenate([open_, nb])
            band += 1
        return dist, parent

    def path_from_field(self, parent: np.ndarray, cell: tuple[int, int]) -> list[tuple[int, int]]:
        """Cells from ``cell`` to the field's source, following parents."""
        i = self.index(*cell)
        out = [cell]
        while parent[i] >= 0:
            i = int(parent[i])
            out.append(self.cell(i))
        return out


def _follow(parent: np.ndarray, start: int, root: int, base: int) -> list[int]:
    """Flat indices (minus ``base``) from ``start`` back to ``root`` along parents."""
    out = [start - base]
    i = start
    while i != root:
        i = int(parent[i])
        out.append(i - base)
    return out


def _octile(r0: float, c0: float, r1: float, c1: float) -> float:
    dr, dc = abs(r1 - r0), abs(c1 - c0)
    return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)
