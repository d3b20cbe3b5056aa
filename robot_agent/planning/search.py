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
#: _OK[bits, k]: whether bit k of a cell's move mask is set (one lookup instead of mask and compare).
_OK = (np.arange(256, dtype=np.uint16)[:, None] >> np.arange(8)) & 1 == 1


class _Scratch:
    """Reusable per-search arrays for grids of ``n`` padded cells, both fronts interleaved (2n).

    Index 2i is cell i of the forward front (from the start), 2i+1 the same cell of the backward one
    (from the goal), so a cell's other front is ``j ^ 1`` and one set of numpy calls advances both.
    """

    _pool: dict[int, _Scratch] = {}

    def __init__(self, n: int) -> None:
        self.dist = np.empty(2 * n)  # true distances (cells) from the start / to the goal
        self.pot = np.empty(2 * n, dtype=np.float32)  # what the front adds to a distance to rank cells
        self.move = np.empty(2 * n, dtype=np.int8)  # the move that reached each cell (its parent)
        self.queued = np.empty(2 * n, dtype=bool)  # reached once: a cell is queued once, never again

    @classmethod
    def get(cls, n: int) -> _Scratch:
        if n not in cls._pool:
            cls._pool.clear()  # one map per process: do not keep the arrays of another size
            cls._pool[n] = cls(n)
        return cls._pool[n]

    @classmethod
    def release(cls) -> None:
        """Hand the arrays back (7 MB on a 500 x 500 grid): bids no longer search, only the driver does, a
        few times per task, so keeping them resident would only raise the robot's peak when a distance
        field is swept (``leg_from``) on top of them."""
        cls._pool.clear()


def release_scratch() -> None:
    """Free the searches' arrays until the next search (``_Scratch.release``)."""
    _Scratch.release()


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
        self._rows = np.arange(-1.0, h + 1.0, dtype=np.float32)[:, None]
        self._cols = np.arange(-1.0, w + 1.0, dtype=np.float32)[None, :]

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
        # Bands of the ranking key (distance + potential) one smallest key step wide, less the float32
        # potential's rounding: a cell of one band is then never improved by a cell of a later band.
        eps = 64.0 * focus * sum(self.shape) * 2.0**-24
        width = (1.0 - focus) - eps
        sc = _Scratch.get(self.n)
        dist, pot, move, queued = sc.dist, self._potential(start, goal, focus, sc), sc.move, sc.queued
        dist.fill(np.inf)
        queued.fill(False)
        roots = np.array([2 * s, 2 * t + 1], dtype=np.int64)
        dist[roots] = 0.0
        queued[roots] = True
        open_ = roots
        off2, costs, okbits, oktab = 2 * self.offsets, self.costs, self.okbits, _OK
        best, meet, band = math.inf, -1, 0
        # A meeting cell's two keys sum to its path length minus focus * h(start, goal), plus rounding.
        stop = focus * _octile(*start, *goal) - 4.0 * eps
        while open_.size and 2 * band * width < best - stop:
            band += 1
            sel = dist[open_] + pot[open_] < band * width
            cur = open_[sel]
            if not cur.size:
                continue
            open_ = open_[~sel]
            nb = cur[:, None] + off2
            cost = dist[cur][:, None] + costs
            idx = np.flatnonzero(oktab[okbits[cur >> 1]] & (cost < dist[nb]))
            if not idx.size:
                continue
            nb, cost, k = nb.ravel()[idx], cost.ravel()[idx], idx & 7
            np.minimum.at(dist, nb, cost)
            won = dist[nb] == cost
            nb, k = nb[won], k[won]
            move[nb] = k
            nb = nb[move[nb] == k]  # one entry per cell: the tied parent written last
            total = dist[nb] + dist[nb ^ 1]
            j = int(total.argmin())
            if total[j] < best:
                best, meet = float(total[j]), int(nb[j])
            nb = nb[~queued[nb]]
            queued[nb] = True
            open_ = np.concatenate([open_, nb])
            if best == math.inf and band % 8 == 0 and ((open_ & 1).all() or not (open_ & 1).any()):
                return None  # one front has run out of cells without meeting the other
        if meet < 0:
            return None
        m = meet & ~1
        forward = _follow(move, off2, m, 2 * s)
        backward = _follow(move, off2, m + 1, 2 * t + 1)
        cells = [self.cell(i >> 1) for i in reversed(forward)] + [self.cell(i >> 1) for i in backward[1:]]
        return best, cells

    def _potential(self, start: tuple[int, int], goal: tuple[int, int], focus: float, sc: _Scratch) -> np.ndarray:
        """The keys' potentials in ``sc.pot``: p(v) - p(start) for the forward front, p(goal) - p(v) for
        the backward one, with p(v) = focus * (h(v, goal) - h(start, v)) / 2."""
        shape = (self.shape[0] + 2, self.width)
        # Worked out in contiguous float32 grids borrowed from ``sc.dist`` (filled after this).
        fwd, tmp = sc.dist.view(np.float32)[: 2 * self.n].reshape((2, *shape))
        fwd.fill(0.0)
        if focus > 0.0:
            half = np.float32(0.5 * focus)
            for (r, c), sign in ((goal, half), (start, -half)):
                dr = np.abs(self._rows - np.float32(r))
                dc = np.abs(self._cols - np.float32(c))
                # octile = |dr| + |dc| + (sqrt2 - 2) min(|dr|, |dc|); the same operations, in place
                np.minimum(dr, dc, out=tmp)
                tmp *= sign * np.float32(SQRT2 - 2.0)
                fwd += tmp
                fwd += sign * dr
                fwd += sign * dc
            fwd -= fwd[start[0] + 1, start[1] + 1]
        pairs = sc.pot.reshape((*shape, 2))
        pairs[..., 0] = fwd
        # p(goal) - p(v) = (p(goal) - p(start)) - (p(v) - p(start))
        np.subtract(fwd[goal[0] + 1, goal[1] + 1], fwd, out=pairs[..., 1])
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
        moves = np.full(n, -1, dtype=np.int8)
        if not self.is_free(*source):
            return dist, moves
        s = self.index(*source)
        self._sweep(s, dist, moves)
        return dist, self._parent_moves(s, dist, moves)

    def _sweep(self, s: int, dist: np.ndarray, mark: np.ndarray) -> None:
        """Bucket Dijkstra from flat index ``s`` into ``dist`` (``mark``: an int8 scratch array).

        Bucket k holds the cells whose distance lies in [k, k+1): all final once bucket k comes up,
        since every step costs at least 1. Expanding bucket k only fills buckets k+1 and k+2 (steps
        cost at most sqrt 2), and a cell never changes bucket once reached (a later, shorter way to it
        comes from a later bucket, so it is at least as long as the bucket k+1 it would need to leave),
        so each cell is queued once, when first reached.
        """
        offsets, costs, okbits = self.offsets, self.costs, self.okbits
        dist[s] = 0.0
        buckets: dict[int, list[np.ndarray]] = {0: [np.array([s], dtype=np.int64)]}
        band = 0
        while buckets:
            parts = buckets.pop(band, None)
            band += 1
            if parts is None:
                continue
            cur = parts[0] if len(parts) == 1 else np.concatenate(parts)
            nb = cur[:, None] + offsets
            cost = dist[cur][:, None] + costs
            before = dist[nb]
            keep = np.flatnonzero(_OK[okbits[cur]] & (cost < before))
            if not keep.size:
                continue
            nb, cost, k = nb.ravel()[keep], cost.ravel()[keep], keep & 7
            np.minimum.at(dist, nb, cost)
            first = before.ravel()[keep] == np.inf
            nb, k = nb[first], k[first]
            mark[nb] = k
            nb = nb[mark[nb] == k]  # one entry per newly reached cell
            far = dist[nb] >= band + 1
            for b, sel in ((band, ~far), (band + 1, far)):
                part = nb[sel]
                if part.size:
                    buckets.setdefault(b, []).append(part)

    def _parent_moves(self, s: int, dist: np.ndarray, moves: np.ndarray, rows: int = 64) -> np.ndarray:
        """Each reached cell's move from its parent (into ``moves``), choosing among tied parents the one
        best aligned with the line from the source; one pass per move over ``rows`` grid rows at a time,
        so the temporaries stay small."""
        n, w = self.n, self.width
        moves.fill(-1)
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


def _follow(move: np.ndarray, off2: np.ndarray, start: int, root: int) -> list[int]:
    """Interleaved indices from ``start`` back to ``root``, undoing the move that reached each one."""
    out = [start]
    i = start
    steps = off2.tolist()
    while i != root:
        i -= steps[move[i]]
        out.append(i)
    return out


def _octile(r0: float, c0: float, r1: float, c1: float) -> float:
    dr, dc = abs(r1 - r0), abs(c1 - c0)
    return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)
