"""World <-> occupancy grid: merge occupied cells into few rectangles, rasterise shapes, build the message.

Cell ``(row, col)`` covers ``[ox + col*res, ox + (col+1)*res) x [oy + row*res, oy + (row+1)*res)``; row 0 is
the bottom row, as in ``protocol.messages.OccupancyGrid``. Values: 0 free, 100 occupied, -1 unknown.

``to_occupancy_grid(world_map)`` is the helper other processes' tests and tools use to get the exact grid
the world serves on its MAP queryable; robots and stations receive that message, they never import this.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from protocol.messages import MapInfo, OccupancyGrid, Point, Pose, StationSite

FREE, OCCUPIED, UNKNOWN = 0, 100, -1
Rect = tuple[float, float, float, float]


def merge_cells(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of ``mask`` exactly with few axis-aligned rectangles.

    Returns ``(col0, row0, col1, row1)`` half-open cell ranges. Runs of cells in a row are found with numpy;
    a run that continues unchanged in the next row grows the same rectangle, so walls and blocks become one
    rectangle each instead of one body per pixel.
    """
    mask = np.asarray(mask, dtype=bool)
    height = mask.shape[0]
    padded = np.zeros((height, mask.shape[1] + 2), np.int8)
    padded[:, 1:-1] = mask
    edges = np.diff(padded, axis=1)
    open_: dict[tuple[int, int], int] = {}
    rects: list[tuple[int, int, int, int]] = []
    for r in range(height):
        starts = np.flatnonzero(edges[r] == 1)
        ends = np.flatnonzero(edges[r] == -1)
        runs = set(zip(starts.tolist(), ends.tolist(), strict=True))
        for run in [k for k in open_ if k not in runs]:
            rects.append((run[0], open_.pop(run), run[1], r))
        for run in runs:
            open_.setdefault(run, r)
    rects.extend((c0, r0, c1, height) for (c0, c1), r0 in open_.items())
    rects.sort(key=lambda q: (q[1], q[0]))
    return rects


def cells_to_rects(mask: np.ndarray, resolution: float, origin: tuple[float, float]) -> list[Rect]:
    """``merge_cells`` in world coordinates: ``(x0, y0, x1, y1)`` in metres."""
    ox, oy = origin
    return [
        (ox + c0 * resolution, oy + r0 * resolution, ox + c1 * resolution, oy + r1 * resolution)
        for c0, r0, c1, r1 in merge_cells(mask)
    ]


def rasterize(
    shape: tuple[int, int],
    resolution: float,
    origin: tuple[float, float],
    rects: Iterable[Rect] = (),
    polygons: Iterable[Sequence[tuple[float, float]]] = (),
) -> np.ndarray:
    """An int8 grid of ``shape`` (rows, cols): cells whose centre lies in a rectangle or polygon are occupied."""
    rows, cols = shape
    grid = np.zeros(shape, np.int8)
    xs = origin[0] + (np.arange(cols) + 0.5) * resolution
    ys = origin[1] + (np.arange(rows) + 0.5) * resolution
    for x0, y0, x1, y1 in rects:
        cs = np.flatnonzero((xs >= x0) & (xs < x1))
        rs = np.flatnonzero((ys >= y0) & (ys < y1))
        if cs.size and rs.size:
            grid[rs[0] : rs[-1] + 1, cs[0] : cs[-1] + 1] = OCCUPIED
    for poly in polygons:
        pts = np.asarray(poly, float)
        x0, y0 = pts.min(axis=0)
        x1, y1 = pts.max(axis=0)
        cs = np.flatnonzero((xs >= x0) & (xs <= x1))
        rs = np.flatnonzero((ys >= y0) & (ys <= y1))
        if not (cs.size and rs.size):
            continue
        gx, gy = np.meshgrid(xs[cs], ys[rs])
        inside = _points_in_polygon(gx.ravel(), gy.ravel(), pts).reshape(gx.shape)
        block = grid[rs[0] : rs[-1] + 1, cs[0] : cs[-1] + 1]
        block[inside] = OCCUPIED
    return grid


def _points_in_polygon(x: np.ndarray, y: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Even-odd rule, vectorised over points."""
    inside = np.zeros(x.shape, bool)
    j = len(pts) - 1
    for i in range(len(pts)):
        xi, yi = pts[i]
        xj, yj = pts[j]
        crosses = (yi > y) != (yj > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = (xj - xi) * (y - yi) / (yj - yi) + xi
        inside ^= crosses & (x < x_at)
        j = i
    return inside


def to_occupancy_grid(world_map, include_grid: bool = True) -> OccupancyGrid:
    """The ``protocol`` message of a ``maps.WorldMap``: grid, stations with dock points, spawn poses."""
    grid = world_map.grid
    info = MapInfo(
        name=world_map.name,
        resolution=world_map.resolution,
        width=int(grid.shape[1]),
        height=int(grid.shape[0]),
        origin=Pose(x=world_map.origin[0], y=world_map.origin[1], theta=0.0),
    )
    stations = [
        StationSite(
            id=s.id, pose=Pose(x=s.pose[0], y=s.pose[1], theta=s.pose[2]), docks=[Point(x=x, y=y) for x, y in s.docks]
        )
        for s in world_map.stations
    ]
    spawns = [Pose(x=x, y=y, theta=th) for x, y, th in world_map.spawns]
    data = np.ascontiguousarray(grid, dtype=np.int8).tobytes() if include_grid else b""
    return OccupancyGrid(info=info, data=data, stations=stations, spawns=spawns)


def grid_array(msg: OccupancyGrid) -> np.ndarray:
    """The cells of an ``OccupancyGrid`` message as an int8 array (rows from the bottom)."""
    return np.frombuffer(msg.data, np.int8).reshape(msg.info.height, msg.info.width)
