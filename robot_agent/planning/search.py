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

Memory: a robot plans on one map, so the per-search arrays (distances, parents, settled flags,
potential) live in one scratch set per grid size, reused by every search instead of being
allocated (and page-faulted in) three times per bid; the allowed moves are one bit mask byte per
cell, not eight booleans; a distance field keeps each cell's move towards its parent (int8).
"""

from __future__ import annotations

import math

import numpy as np

SQRT2 = math.sqrt(2.0)
#: Straight moves first, then diagonals; costs in cells.
_MOVES = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]
_COSTS = np.array([1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2])


class _Scratch:
    """Reusable per-search arrays for grids of ``n`` padded cells (both fronts: 2n)."""

    _pool: dict[int, _Scratch] = {}

    def __init__(self, n: int) -> None:
        self.dist = np.empty(2 * n)
        self.parent = np.empty(2 * n, dtype=np.int32)
        self.settled = np.empty(2 * n, dtype=bool)
        self.pot = np.empty(n)
        self.tag = np.empty(2 * n, dtype=np.int32)

    @classmethod
    def get(cls, n: int) -> _Scratch:
        if n not in cls._pool:
            cls._pool.clear()  # one map per process: do not keep the arrays of another size
            cls._pool[n] = cls(n)
        return cls._pool[n]


def _last_of_each(cur: np.ndarray, sc: _Scratch) -> np.ndarray:
    """``cur`` without repeats, keeping each cell's last occurrence, in order (cells can be queued twice)."""
    ar = np.arange(cur.size, dtype=np.int32)
    sc.tag[cur] = ar
    return cur[sc.tag[cur] == ar]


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
        # bit k of okbits[i]: the move k from cell i stays on free cells; a diagonal also needs both
        # straight neighbours free (the robot must not cut a corner).
        p = padded
        bits = np.zeros((h + 2, w + 2), dtype=np.uint8)
        inner = p[1:-1, 1:-1]
        for k, (dr, dc) in enumerate(_MOVES):
            dest = p[1 + dr : h + 1 + dr, 1 + dc : w + 1 + dc]
            m = inner & dest
            if dr and dc:
                m = m & p[1 + dr : h + 1 + dr, 1 : w + 1] & p[1 : h + 1, 1 + dc : w + 1 + dc]
            bits[1:-1, 1:-1] |= m.view(np.uint8) << k
        self.okbits = bits.ravel()
        self._bit = (np.uint8(1) << np.arange(8, dtype=np.uint8)).astype(np.uint8)
        self._rows = np.arange(-1.0, h + 1.0)[:, None]
        self._cols = np.arange(-1.0, w + 1.0)[None, :]

    def ok(self, cells: np.ndarray) -> np.ndarray:
        """ok[i, k]: move k from cell i stays on free cells (a diagonal also needs both straight neighbours)."""
        return (self.okbits[cells][:, None] & self._bit) != 0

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
        sc = _Scratch.get(n)
        pot = self._potential(start, goal, focus, sc)
        dist, parent, settled = sc.dist, sc.parent, sc.settled  # parent is only read along settled paths
        dist.fill(np.inf)
        settled.fill(False)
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
                cur = _last_of_each(cur, sc)  # a cell may have been queued more than once: keep one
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
                keep = self.ok(cell) & (cost < dist[nb])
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

    def _potential(self, start: tuple[int, int], goal: tuple[int, int], focus: float, sc: _Scratch) -> np.ndarray:
        """The forward potential of every cell (the backward one is its negation), in ``sc.pot``."""
        shape = (self.shape[0] + 2, self.width)
        pot, tmp = sc.pot.reshape(shape), sc.dist[: self.n].reshape(shape)  # dist is filled after this
        pot.fill(0.0)
        if focus == 0.0:
            return sc.pot
        half = 0.5 * focus
        for (r, c), sign in ((goal, half), (start, -half)):
            dr = np.abs(self._rows - r)
            dc = np.abs(self._cols - c)
            # octile = |dr| + |dc| + (sqrt2 - 2) min(|dr|, |dc|); the same operations, in place
            np.minimum(dr, dc, out=tmp)
            tmp *= sign * (SQRT2 - 2.0)
            pot += tmp
            pot += sign * dr
            pot += sign * dc
        return sc.pot

    def distance_field(self, source: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Distances (cells) from ``source`` to every cell, and each cell's move towards its parent.

        Both are flat arrays over the padded grid (``path_from_field`` walks the moves); unreachable
        cells read inf and -1. Of the parents that tie, a cell keeps the one whose direction is closest
        to the straight line towards the source, so a walk down the field hugs the line of sight and
        smooths into as few, as short segments as a search's path does.
        """
        n = self.n
        dist = np.full(n, np.inf)
        if not self.is_free(*source):
            return dist, np.full(n, -1, dtype=np.int8)
        s = self.index(*source)
        self._sweep(s, dist)
        return dist, self._parent_moves(s, dist)

    def _sweep(self, s: int, dist: np.ndarray) -> None:
        """Bucket Dijkstra from flat index ``s`` into ``dist``.

        Bucket k holds the cells whose distance lies in [k, k+1): all final once bucket k comes up,
        since every step costs at least 1. Expanding bucket k only fills buckets k+1 and k+2 (steps
        cost at most sqrt 2), and every entry of a cell lands in one bucket, so nothing is stale.
        """
        tag = _Scratch.get(self.n).tag
        offsets, costs, okbits, bit = self.offsets, self.costs, self.okbits, self._bit
        dist[s] = 0.0
        buckets: dict[int, list[np.ndarray]] = {0: [np.array([s], dtype=np.int64)]}
        band = 0
        while buckets:
            parts = buckets.pop(band, None)
            band += 1
            if parts is None:
                continue
            cur = parts[0] if len(parts) == 1 else np.concatenate(parts)
            if cur.size > 1:  # a cell queued twice (two parents) is expanded once
                ar = np.arange(cur.size, dtype=np.int32)
                tag[cur] = ar
                cur = cur[tag[cur] == ar]
            nb = cur[:, None] + offsets
            cost = dist[cur][:, None] + costs
            keep = ((okbits[cur][:, None] & bit) != 0) & (cost < dist[nb])
            nb, cost = nb[keep], cost[keep]
            if nb.size:
                np.minimum.at(dist, nb, cost)
                won = dist[nb] == cost
                nb, cost = nb[won], cost[won]
                far = cost >= band + 1
                for k, sel in ((band, ~far), (band + 1, far)):
                    part = nb[sel]
                    if part.size:
                        buckets.setdefault(k, []).append(part)

    def _parent_moves(self, s: int, dist: np.ndarray, rows: int = 64) -> np.ndarray:
        """Each reached cell's move from its parent, choosing among tied parents the one best aligned
        with the line from the source; one pass per move over ``rows`` grid rows at a time, so the
        temporaries stay small."""
        n, w = self.n, self.width
        moves = np.full(n, -1, dtype=np.int8)
        sr, sc = divmod(s, w)
        cols = np.arange(w, dtype=np.float32) - sc
        units = [(dr / math.hypot(dr, dc), dc / math.hypot(dr, dc)) for dr, dc in _MOVES]
        for r0 in range(1, n // w - 1, rows):  # the padding rows are never reached
            r1 = min(r0 + rows, n // w - 1)
            lo, hi = r0 * w, r1 * w
            vr = np.repeat(np.arange(r0, r1, dtype=np.float32) - sr, w)
            vc = np.tile(cols, r1 - r0)
            norm = np.hypot(vr, vc)
            norm[norm == 0] = 1.0
            vr /= norm
            vc /= norm
            here = dist[lo:hi]
            best = np.full(hi - lo, np.inf, dtype=np.float32)
            out = moves[lo:hi]
            for k, off in enumerate(self.offsets.tolist()):
                # cell i reached by move k comes from i - off, which must lie in the array
                a, b = max(lo, off) - lo, min(hi, n + off) - lo
                src = slice(lo + a - off, lo + b - off)
                ok = (self.okbits[src] & self._bit[k]) != 0
                with np.errstate(invalid="ignore"):  # inf - inf where neither is reached
                    ok &= np.abs(dist[src] + self.costs[k] - here[a:b]) < 1e-9
                turn = -(units[k][0] * vr[a:b] + units[k][1] * vc[a:b])
                better = ok & (turn < best[a:b])
                best[a:b][better] = turn[better]
                out[a:b][better] = k
        moves[s] = -1
        return moves

    def path_from_field(self, moves: np.ndarray, cell: tuple[int, int]) -> list[tuple[int, int]]:
        """Cells from ``cell`` to the field's source, following the moves towards each parent."""
        i = self.index(*cell)
        out = [cell]
        offsets = self.offsets.tolist()
        while moves[i] >= 0:
            i -= offsets[moves[i]]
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
