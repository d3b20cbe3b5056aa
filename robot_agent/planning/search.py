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
        ok = ok.reshape(self.n, 8)
        self.ok2 = np.concatenate([ok, ok])

    def index(self, row: int, col: int) -> int:
        return (row + 1) * self.width + col + 1

    def cell(self, index: int) -> tuple[int, int]:
        r, c = divmod(int(index), self.width)
        return r - 1, c - 1

    def is_free(self, row: int, col: int) -> bool:
        h, w = self.shape
        return 0 <= row < h and 0 <= col < w and bool(self.free[self.index(row, col)])

    def shortest_path(
        self, start: tuple[int, int], goal: tuple[int, int]
    ) -> tuple[float, list[tuple[int, int]]] | None:
        """Length (in cells) and cells of an optimal path, or None when the goal is unreachable."""
        if not (self.is_free(*start) and self.is_free(*goal)):
            return None
        s, t = self.index(*start), self.index(*goal)
        if s == t:
            return 0.0, [start]
        n = self.n
        dist = np.full(2 * n, np.inf)
        parent = np.full(2 * n, -1, dtype=np.int64)
        settled = np.zeros(2 * n, dtype=bool)
        tag = np.empty(2 * n, dtype=np.int64)
        dist[s] = 0.0
        dist[n + t] = 0.0
        open_ = np.array([s, n + t], dtype=np.int64)
        best, meet, band = math.inf, -1, 0
        while open_.size and 2 * band < best:
            sel = dist[open_] < band + 1
            cur = open_[sel]
            open_ = open_[~sel]
            cur = cur[~settled[cur]]
            if cur.size:
                ar = np.arange(cur.size)
                tag[cur] = ar
                cur = cur[tag[cur] == ar]  # drop duplicates, keep one of each
                settled[cur] = True
                nb = cur[:, None] + self.offsets
                cost = dist[cur][:, None] + self.costs
                src = np.broadcast_to(cur[:, None], nb.shape)
                m = self.ok2[cur]
                nb, cost, src = nb[m], cost[m], src[m]
                better = cost < dist[nb]
                nb, cost, src = nb[better], cost[better], src[better]
                if nb.size:
                    np.minimum.at(dist, nb, cost)
                    won = dist[nb] == cost
                    parent[nb[won]] = src[won]
                    other = np.where(nb < n, nb + n, nb - n)
                    total = dist[nb] + dist[other]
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
        return best, cells

    def distance_field(self, source: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Distances (cells) from ``source`` to every cell, and each cell's parent towards it.

        Both are flat arrays over the padded grid; unreachable cells read inf and -1.
        """
        n = self.n
        dist = np.full(n, np.inf)
        parent = np.full(n, -1, dtype=np.int64)
        if not self.is_free(*source):
            return dist, parent
        settled = np.zeros(n, dtype=bool)
        tag = np.empty(n, dtype=np.int64)
        s = self.index(*source)
        dist[s] = 0.0
        open_ = np.array([s], dtype=np.int64)
        ok = self.ok2[:n]
        band = 0
        while open_.size:
            sel = dist[open_] < band + 1
            cur = open_[sel]
            open_ = open_[~sel]
            cur = cur[~settled[cur]]
            if cur.size:
                ar = np.arange(cur.size)
                tag[cur] = ar
                cur = cur[tag[cur] == ar]
                settled[cur] = True
                nb = cur[:, None] + self.offsets
                cost = dist[cur][:, None] + self.costs
                src = np.broadcast_to(cur[:, None], nb.shape)
                m = ok[cur]
                nb, cost, src = nb[m], cost[m], src[m]
                better = cost < dist[nb]
                nb, cost, src = nb[better], cost[better], src[better]
                if nb.size:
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
