"""Waiting spots of a station: where robots queued for a dock stand, clear of the docks' approach.

Derived from the map and the station's pose, once the world's map has answered: points of a lattice
around the docks on free cells (a robot and a margin fit there), outside the approach of every dock (a
disc round it, and the lane in front of it, away from the station) and off the map's walls, nearest to
the docks first. The same map and pose always give the same spots, so a restarted station hands out the
spots it handed out before.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.messages import OccupancyGrid, Point, Pose
from protocol.messages.station import DOCK_APPROACH_M

#: No robot drives within this of a dock it does not hold (the protocol's, which robots read too).
APPROACH_M = DOCK_APPROACH_M
#: Metres between neighbouring spots: room for a robot to leave its spot between two standing ones.
SPACING_M = 1.2
#: A robot (0.25 m) and its clearance from walls fit around a spot.
WALL_CLEARANCE_M = 0.5
#: The lane kept free in front of each dock (away from the station): its length and half width.
LANE_M, LANE_HALF_M = 2.5, 0.7


def waiting_spots(grid: OccupancyGrid | None, pose: Pose, docks: list[Point], count: int = 16,
                  reach_m: float = 7.0) -> list[Point]:  # fmt: skip
    """Up to ``count`` spots, nearest to the docks first (ties by angle, so the order is fixed)."""
    if not docks:
        return []
    cx = sum(d.x for d in docks) / len(docks)
    cy = sum(d.y for d in docks) / len(docks)
    free = _free_cells(grid)
    heading = (math.cos(pose.theta), math.sin(pose.theta))
    found: list[tuple[float, float, Point]] = []
    steps = int(reach_m / SPACING_M)
    for i in range(-steps, steps + 1):
        for j in range(-steps, steps + 1):
            x, y = cx + i * SPACING_M, cy + j * SPACING_M
            d = math.hypot(x - cx, y - cy)
            if d > reach_m or not _clear_of_docks(x, y, docks, heading):
                continue
            if free is not None and not free(x, y):
                continue
            found.append((round(d, 6), round(math.atan2(y - cy, x - cx), 6), Point(x=x, y=y)))
    found.sort(key=lambda f: (f[0], f[1]))
    return [p for _, _, p in found[:count]]


def _clear_of_docks(x: float, y: float, docks: list[Point], heading: tuple[float, float]) -> bool:
    for d in docks:
        dx, dy = x - d.x, y - d.y
        if math.hypot(dx, dy) < APPROACH_M + WALL_CLEARANCE_M:
            return False
        along = dx * heading[0] + dy * heading[1]
        across = -dx * heading[1] + dy * heading[0]
        if -0.5 <= along <= LANE_M and abs(across) <= LANE_HALF_M + WALL_CLEARANCE_M:
            return False
    return True


def _free_cells(grid: OccupancyGrid | None):
    """``free(x, y)``: no occupied or unknown cell within ``WALL_CLEARANCE_M`` and inside the map."""
    if grid is None:
        return None
    info = grid.info
    cells = np.frombuffer(grid.data, dtype=np.int8)
    if cells.size != info.width * info.height:
        return None
    blocked = (cells.reshape(info.height, info.width) >= 50) | (cells.reshape(info.height, info.width) < 0)
    r = math.ceil(WALL_CLEARANCE_M / info.resolution)

    def free(x: float, y: float) -> bool:
        col = int((x - info.origin.x) / info.resolution)
        row = int((y - info.origin.y) / info.resolution)
        if row - r < 0 or col - r < 0 or row + r >= info.height or col + r >= info.width:
            return False
        return not bool(blocked[row - r : row + r + 1, col - r : col + r + 1].any())

    return free
