"""The planner's view of a map: a boolean "blocked" grid with its resolution and origin.

Row 0 is the bottom row and cell (0, 0) is the lower-left cell at ``origin`` (the convention of
``protocol.messages.OccupancyGrid`` and of ROS maps once their image is flipped).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.messages import OccupancyGrid

#: Occupancy values at or above this are obstacles (0 free, 100 occupied, -1 unknown).
OCCUPIED_AT = 50


@dataclass(frozen=True)
class GridMap:
    """A blocked/free grid: ``blocked[row, col]`` with row 0 at the bottom."""

    blocked: np.ndarray
    resolution: float
    origin_x: float = 0.0
    origin_y: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if self.blocked.ndim != 2 or self.blocked.size == 0:
            raise ValueError(f"map {self.name!r}: grid must be a non-empty 2-D array, got shape {self.blocked.shape}")
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise ValueError(f"map {self.name!r}: resolution must be a positive number, got {self.resolution}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocked.shape

    @property
    def size_m(self) -> tuple[float, float]:
        """Width and height in metres."""
        return self.blocked.shape[1] * self.resolution, self.blocked.shape[0] * self.resolution

    @classmethod
    def from_array(
        cls, occupancy: np.ndarray, resolution: float, origin: tuple[float, float] = (0.0, 0.0), *, unknown_free=False
    ) -> GridMap:
        """From occupancy values (0 free, 100 occupied, -1 unknown) or a boolean blocked array."""
        occ = np.asarray(occupancy)
        if occ.dtype == bool:
            blocked = occ.copy()
        else:
            blocked = occ >= OCCUPIED_AT
            if not unknown_free:
                blocked |= occ < 0
        return cls(blocked, float(resolution), float(origin[0]), float(origin[1]))

    @classmethod
    def from_occupancy_grid(cls, msg: OccupancyGrid, *, unknown_free: bool = False) -> GridMap:
        """From the world's map message; the origin's heading must be zero."""
        info = msg.info
        if abs(info.origin.theta) > 1e-9:
            raise ValueError(f"map {info.name!r}: rotated origins are not supported (theta={info.origin.theta})")
        if len(msg.data) != info.width * info.height:
            raise ValueError(
                f"map {info.name!r}: data has {len(msg.data)} cells, expected width*height = {info.width * info.height}"
            )
        occ = np.frombuffer(msg.data, dtype=np.int8).reshape(info.height, info.width)
        grid = cls.from_array(occ, info.resolution, (info.origin.x, info.origin.y), unknown_free=unknown_free)
        return GridMap(grid.blocked, grid.resolution, grid.origin_x, grid.origin_y, info.name)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The (row, col) holding point (x, y); may lie outside the grid."""
        return math.floor((y - self.origin_y) / self.resolution), math.floor((x - self.origin_x) / self.resolution)

    def center_of(self, row: int, col: int) -> tuple[float, float]:
        """World coordinates of a cell centre."""
        return self.origin_x + (col + 0.5) * self.resolution, self.origin_y + (row + 0.5) * self.resolution

    def inside(self, row: int, col: int) -> bool:
        return 0 <= row < self.blocked.shape[0] and 0 <= col < self.blocked.shape[1]

    def resampled(self, resolution: float) -> GridMap:
        """The same map at another resolution; a coarse cell is blocked if any fine cell it overlaps is."""
        if abs(resolution - self.resolution) < 1e-12:
            return self
        h, w = self.blocked.shape
        new_w = max(1, math.ceil(w * self.resolution / resolution - 1e-9))
        new_h = max(1, math.ceil(h * self.resolution / resolution - 1e-9))
        rows = _max_pool_axis(self.blocked, self.resolution, resolution, new_h, axis=0)
        out = _max_pool_axis(rows, self.resolution, resolution, new_w, axis=1)
        return GridMap(out, resolution, self.origin_x, self.origin_y, self.name)


def _max_pool_axis(a: np.ndarray, fine: float, coarse: float, n_out: int, axis: int) -> np.ndarray:
    """OR-reduce along ``axis``: output cell j covers [j*coarse, (j+1)*coarse)."""
    n_in = a.shape[axis]
    edges = np.arange(n_in + 1) * fine
    first = np.minimum(np.floor(edges[:-1] / coarse + 1e-9).astype(np.int64), n_out - 1)
    last = np.minimum(np.ceil(edges[1:] / coarse - 1e-9).astype(np.int64) - 1, n_out - 1)
    out = np.zeros((n_out, a.shape[1]) if axis == 0 else (a.shape[0], n_out), dtype=bool)
    # A fine cell straddling a coarse boundary marks both coarse cells.
    for target in (first, last):
        if axis == 0:
            np.logical_or.at(out, target, a)
        else:
            np.logical_or.at(out.T, target, a.T)
    return out
