"""Where a robot can actually stop: the intake's reachability rule, the one ``btfleet run`` applies to a scenario.

A point on a map's free cell can still be no place for a robot: on the edge of a block, a robot's centre
stops about its radius short, outside the goal's tolerance, and the task bounces between robots that each
call for help as stuck. So a task's points must lie on the free, reachable space of a coarse working grid
(``WORK_CELL_M``, about 0.2 m: a cell is blocked if any map cell under it is, unknown included, and so is
everything beyond the map's edge), after the obstacles are grown by ``PASSAGE_RADIUS_M`` (a robot's
0.25 m radius plus a margin), and be 4-connected there to a station's pose or one of its docks.

The numbers and the rule are ``fleet/run/generate.py``'s ``Reach`` (the floors keep the station from
importing ``fleet``); ``tests/station/test_reach.py`` holds the two to the same answers on the same maps.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.messages import OccupancyGrid

from .legs import _inflate

#: Radius kept from obstacles: a robot (0.25 m) plus a margin (``fleet.run.generate.PASSAGE_RADIUS_M``).
PASSAGE_RADIUS_M = 0.35
#: Working-grid cell size (m) (``fleet.run.generate.WORK_CELL_M``).
WORK_CELL_M = 0.2
#: A seed (a station's pose or dock) this far at most from a passable cell still seeds it (m).
SEED_M = 2.0


class Reach:
    """Free, reachable space of one map for a task's points: ``problem(x, y)`` says why not, or None."""

    def __init__(self, grid: OccupancyGrid, seeds: list[tuple[float, float]] = ()) -> None:
        info = grid.info
        cells = np.frombuffer(grid.data, np.int8).reshape(info.height, info.width)
        blocked = (cells >= 50) | (cells < 0)
        self.k = max(1, round(WORK_CELL_M / info.resolution))
        self.cell = self.k * info.resolution
        self.ox, self.oy = info.origin.x, info.origin.y
        self.name = info.name
        h, w = -(-info.height // self.k), -(-info.width // self.k)
        padded = np.ones((h * self.k, w * self.k), bool)
        padded[: info.height, : info.width] = blocked
        coarse = padded.reshape(h, self.k, w, self.k).any(axis=(1, 3))
        r = math.ceil(PASSAGE_RADIUS_M / self.cell)
        framed = np.ones((h + 2 * r, w + 2 * r), bool)  # the map's edge counts as a wall
        framed[r : r + h, r : r + w] = coarse
        self.passable = ~_inflate(framed, r)[r : r + h, r : r + w]
        starts = [rc for rc in (self._nearest_passable(x, y) for x, y in seeds) if rc is not None]
        #: Cells reachable from the seeds; without any, every passable cell counts.
        self.component = _flood(starts, self.passable) if starts else self.passable

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        r, c = int((y - self.oy) // self.cell), int((x - self.ox) // self.cell)
        if 0 <= r < self.passable.shape[0] and 0 <= c < self.passable.shape[1]:
            return r, c
        return None

    def problem(self, x: float, y: float) -> str | None:
        """Why a robot cannot stop at (x, y), in the words ``btfleet run`` uses, or None."""
        rc = self.cell_of(x, y)
        where = f"({x:g}, {y:g}) is blocked or unreachable on map {self.name!r}"
        if rc is None or not self.passable[rc]:
            return f"{where}: within {PASSAGE_RADIUS_M:g} m of an obstacle or the map's edge, so a robot stops short"
        if not self.component[rc]:
            return f"{where}: no path to it from the stations"
        return None

    def _nearest_passable(self, x: float, y: float) -> tuple[int, int] | None:
        rc = self.cell_of(x, y)
        if rc is not None and self.passable[rc]:
            return rc
        rows, cols = np.nonzero(self.passable)
        if rows.size == 0:
            return None
        r0, c0 = (y - self.oy) / self.cell - 0.5, (x - self.ox) / self.cell - 0.5
        i = int(np.argmin((rows - r0) ** 2 + (cols - c0) ** 2))
        if math.hypot(rows[i] - r0, cols[i] - c0) * self.cell > SEED_M:
            return None
        return int(rows[i]), int(cols[i])


def _flood(starts: list[tuple[int, int]], free: np.ndarray) -> np.ndarray:
    """Cells of ``free`` 4-connected to ``starts``: whole runs of free cells along rows, then columns, at a
    time, so it takes as many passes as the paths have turns rather than cells."""
    reach = np.zeros_like(free)
    for rc in starts:
        reach[rc] = True
    runs = [_runs(free), _runs(free.T)]
    while True:
        before = int(reach.sum())
        for axis, seg in enumerate(runs):
            view = reach if axis == 0 else reach.T
            hit = np.bincount(seg[view & (seg >= 0)], minlength=int(seg.max()) + 1) > 0
            view |= (seg >= 0) & hit[np.maximum(seg, 0)]
        if int(reach.sum()) == before:
            return reach


def _runs(free: np.ndarray) -> np.ndarray:
    """Each free cell's run id (consecutive free cells of one row share one), -1 for the others."""
    starts = free & ~np.pad(free, ((0, 0), (1, 0)))[:, :-1]
    ids = np.cumsum(starts.ravel()).reshape(free.shape) - 1
    return np.where(free, ids, -1)
