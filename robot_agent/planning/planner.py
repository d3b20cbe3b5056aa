"""The robot's planner: inflated static map + dynamic blocks, exact grid search, smoothed waypoints.

``Planner.plan`` answers the three questions the robot asks of a path: where to drive
(``waypoints``), and the CID inputs ``np`` (number of path segments) and ``d`` (path length, m).
Static distance fields to the stations are cached, so the bid's third leg (goal to the nearest
station) is a lookup plus a walk down the field. ``Planner.estimate`` answers the other static legs
(bids, continue/return) the same way, from fields by target cell (``fields.FieldCache``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from protocol.messages import OccupancyGrid, RangeScan

from .fields import FieldCache
from .grid import GridMap
from .inflate import disk_offsets, inflate
from .legs import leg_of
from .search import SQRT2, SearchGrid, release_scratch
from .smooth import segment_clear, string_pull

Point = tuple[float, float]


@dataclass(frozen=True)
class Plan:
    """A smoothed path: waypoints from start to goal (world metres) and the CID inputs."""

    waypoints: tuple[Point, ...]
    #: Length of the optimal 8-connected grid path, m (before smoothing).
    grid_length: float

    @property
    def np(self) -> int:
        """Number of path segments (the CID's ``np``)."""
        return max(len(self.waypoints) - 1, 0)

    @property
    def d(self) -> float:
        """Path length in metres along the waypoints (the CID's ``d``)."""
        return sum(math.dist(a, b) for a, b in zip(self.waypoints, self.waypoints[1:], strict=False))


@dataclass(frozen=True)
class StationPlan:
    """The path from a point to the nearest station (by path length)."""

    station: str
    plan: Plan


class Planner:
    """Plans on one map for one robot size.

    ``resolution`` is the planning resolution (default: the map's, but no finer than 0.1 m, so a
    3 cm ROS map is planned on a 0.1 m grid; coarsening marks a cell blocked if any part of it is).
    Cells within ``robot_radius + margin`` of an obstacle are blocked. A start or goal that falls
    in the inflated band (a robot parked near a wall, a dock) is snapped to the nearest free
    cell within ``snap_radius`` metres. ``field_dir`` is a directory the robots of a run share
    their distance fields through (``fields.py``); ``field_keep`` fields stay in memory.
    """

    def __init__(
        self,
        grid: GridMap,
        *,
        robot_radius: float = 0.25,
        margin: float = 0.1,
        resolution: float | None = None,
        stations: Mapping[str, Point] | None = None,
        snap_radius: float = 1.0,
        focus: float = 0.6,
        field_dir: str | None = None,
        field_keep: int = 32,
    ) -> None:
        if robot_radius < 0 or margin < 0:
            raise ValueError(f"robot_radius and margin must be >= 0, got {robot_radius} and {margin}")
        res = resolution if resolution is not None else max(grid.resolution, 0.1)
        self.map = grid.resampled(res)
        self.resolution = res
        self.inflation = robot_radius + margin
        self.static_blocked = inflate(self.map.blocked, self.inflation / res)
        self.dynamic_blocked = np.zeros_like(self.static_blocked)
        self.snap_cells = max(math.ceil(snap_radius / res), 0)
        self.focus = focus
        self.stations: dict[str, Point] = dict(stations or {})
        self._static = SearchGrid(~self.static_blocked)
        self._dynamic: SearchGrid | None = None
        self._fields: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.field_cache = FieldCache(self._static, field_dir, keep=field_keep)
        #: Fields from the robot's own recent positions (``leg_from``): moves only, never shared.
        self._own: dict[tuple[int, int], np.ndarray] = {}
        self.own_fields = 0

    @classmethod
    def from_occupancy_grid(cls, msg: OccupancyGrid, **kwargs) -> Planner:
        """From the world's map message; its stations become the recharge targets."""
        stations = {s.id: (s.pose.x, s.pose.y) for s in msg.stations}
        return cls(GridMap.from_occupancy_grid(msg), stations=kwargs.pop("stations", stations), **kwargs)

    # -- planning ---------------------------------------------------------------------------

    def plan(self, start: Point, goal: Point, *, dynamic: bool = True) -> Plan | None:
        """The smoothed shortest path, or None if the goal cannot be reached.

        ``dynamic=False`` ignores blocks marked from scans: estimates for bids and for
        continue/return use the static map, driving uses what the robot has seen.
        """
        search = self._search(dynamic)
        s = self._snap(search, start)
        g = self._snap(search, goal)
        if s is None or g is None:
            return None
        found = search.shortest_path(s, g, focus=self.focus)
        release_scratch()
        if found is None:
            return None
        length, cells = found
        return self._smooth(search, start, goal, cells, length)

    def estimate(self, start: Point, goal: Point) -> Plan | None:
        """The static plan (as ``plan(..., dynamic=False)``), read off a distance field.

        The field of the goal's cell, else the start's (walked from the goal and reversed), else a new
        one for the goal: a task start's field then serves every robot position and the task leg too.
        The grid length is the optimal one; on ties the path may differ from the search's.
        """
        search = self._static
        s = self._snap(search, start)
        g = self._snap(search, goal)
        if s is None or g is None:
            return None
        cache = self.field_cache
        field, reverse = cache.peek(g), False
        if field is None and (field := cache.peek(s)) is not None:
            reverse = True
        if field is None:
            field = cache.get(g)
        head = g if reverse else s
        if not field.reaches(search.index(*head)):
            return None
        cells = search.path_from_field(field.moves, head)
        if reverse:
            cells.reverse()
        return self._smooth(search, start, goal, cells, _grid_length(cells))

    def prefetch(self, points: Iterable[Point]) -> None:
        """Make the fields ``estimate`` will want for these targets ready (shared out over the fleet)."""
        cells = [self._snap(self._static, p) for p in points]
        self.field_cache.prefetch(c for c in cells if c is not None)

    def nearest_station(self, point: Point) -> StationPlan | None:
        """Path from ``point`` to the station nearest by path length (static map), or None."""
        found = self._to_station(point)
        if found is None:
            return None
        sid, cells, length = found
        return StationPlan(sid, self._smooth(self._static, point, self.stations[sid], cells, length))

    def leg_from(self, source: Point, target: Point) -> tuple[float, int] | None:
        """(d m, np) of the static leg from ``source`` to ``target``, off the distance field of ``source``.

        The bid's first leg: one field from the robot's position (computed once for a cell, the last
        two kept) answers the leg to every task start by a walk and ``legs.leg_of`` (no search per bid).
        """
        search = self._static
        s, g = self._snap(search, source), self._snap(search, target)
        if s is None or g is None:
            return None
        moves = self._own.pop(s, None)
        if moves is None:
            moves = search.distance_field(s)[1]
            self.own_fields += 1
        self._own[s] = moves
        while len(self._own) > 2:
            self._own.pop(next(iter(self._own)))
        if not (g == s or moves[search.index(*g)] >= 0):
            return None
        return self._leg(search, search.path_from_field(moves, g)[::-1], source, target)

    def station_leg(self, point: Point) -> tuple[str, float, int] | None:
        """(station, d m, np) of the static leg from ``point`` to the nearest station by path, off the
        station fields (a lookup and a walk, no search): CanReturn's input."""
        found = self._to_station(point)
        if found is None:
            return None
        sid, cells, _length = found
        d, n = self._leg(self._static, cells, point, self.stations[sid])
        return sid, d, n

    def _to_station(self, point: Point) -> tuple[str, list[tuple[int, int]], float] | None:
        """The nearest station by path from ``point`` (static map), the cells there and their length (cells)."""
        search = self._static
        cell = self._snap(search, point)
        if cell is None:
            return None
        best = self._nearest(search.index(*cell))
        if best is None:
            return None
        length, sid = best
        return sid, search.path_from_field(self._fields[sid][1], cell), length

    def _leg(self, search: SearchGrid, cells: list[tuple[int, int]], start: Point, goal: Point) -> tuple[float, int]:
        free = search.free.reshape(search.shape[0] + 2, search.shape[1] + 2)[1:-1, 1:-1]
        pts: list[Point] = [(c + 0.5, r + 0.5) for r, c in cells]
        pts[0], pts[-1] = self._to_cells(start), self._to_cells(goal)
        if len(pts) == 1:
            pts.append(self._to_cells(goal))
        d, n = leg_of(free, pts)
        return d * self.resolution, n

    def _nearest(self, idx: int) -> tuple[float, str] | None:
        best: tuple[float, str] | None = None
        for sid in self.stations:
            field = self._field(sid)
            if field is None:
                continue
            d = float(field[0][idx])
            if d < math.inf and (best is None or d < best[0]):
                best = (d, sid)
        return best

    def warm(self) -> None:
        """Compute the station distance fields now (about 0.1 s each) instead of at the first bid."""
        self.prefetch(self.stations.values())
        for sid in self.stations:
            self._field(sid)

    # -- dynamic obstacles ------------------------------------------------------------------

    def block_points(self, points: Iterable[Point], radius: float | None = None) -> int:
        """Mark cells within ``radius`` (default: the inflation radius) of each point as blocked.

        Returns how many cells became blocked. Later ``plan(..., dynamic=True)`` calls avoid them.
        """
        pts = np.asarray(points if isinstance(points, np.ndarray) else list(points), dtype=float).reshape(-1, 2)
        if pts.size == 0:
            return 0
        r = self.inflation if radius is None else radius
        rows = np.floor((pts[:, 1] - self.map.origin_y) / self.resolution).astype(np.int64)
        cols = np.floor((pts[:, 0] - self.map.origin_x) / self.resolution).astype(np.int64)
        h, w = self.dynamic_blocked.shape
        before = int(self.dynamic_blocked.sum())
        for dr, dc in disk_offsets(r / self.resolution):
            rr, cc = rows + dr, cols + dc
            inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            self.dynamic_blocked[rr[inside], cc[inside]] = True
        self._dynamic = None
        return int(self.dynamic_blocked.sum()) - before

    def block_scan(self, pose: tuple[float, float, float], scan: RangeScan, radius: float | None = None) -> int:
        """Block around every scan hit (rays shorter than ``range_max``), seen from ``pose`` (x, y, theta)."""
        return self.block_points(scan_hits(pose, scan), radius)

    def clear_dynamic(self) -> None:
        """Forget every dynamic block."""
        self.dynamic_blocked[:] = False
        self._dynamic = None

    def path_clear(self, waypoints: Iterable[Point], *, dynamic: bool = True) -> bool:
        """Whether every segment of ``waypoints`` is still collision-free (else: replan)."""
        free = ~self._blocked(dynamic)
        pts = [self._to_cells(p) for p in waypoints]
        return all(segment_clear(free, a, b) for a, b in itertools.pairwise(pts))

    def is_free(self, point: Point, *, dynamic: bool = True) -> bool:
        r, c = self.map.cell_of(*point)
        return self.map.inside(r, c) and not self._blocked(dynamic)[r, c]

    # -- internals --------------------------------------------------------------------------

    def _blocked(self, dynamic: bool) -> np.ndarray:
        return self.static_blocked | self.dynamic_blocked if dynamic else self.static_blocked

    def _search(self, dynamic: bool) -> SearchGrid:
        if not dynamic or not self.dynamic_blocked.any():
            return self._static
        if self._dynamic is None:
            self._dynamic = SearchGrid(~(self.static_blocked | self.dynamic_blocked))
        return self._dynamic

    def _to_cells(self, p: Point) -> Point:
        return (p[0] - self.map.origin_x) / self.resolution, (p[1] - self.map.origin_y) / self.resolution

    def _snap(self, search: SearchGrid, p: Point) -> tuple[int, int] | None:
        """The cell of ``p``, or the nearest free cell within the snap radius; None outside the map."""
        r, c = self.map.cell_of(*p)
        if not self.map.inside(r, c):
            return None
        if search.is_free(r, c):
            return r, c
        k = self.snap_cells
        h, w = search.shape
        r0, r1, c0, c1 = max(r - k, 0), min(r + k + 1, h), max(c - k, 0), min(c + k + 1, w)
        window = search.free.reshape(h + 2, w + 2)[r0 + 1 : r1 + 1, c0 + 1 : c1 + 1]
        rr, cc = np.nonzero(window)
        if rr.size == 0:
            return None
        d2 = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
        j = int(d2.argmin())
        if d2[j] > k * k:
            return None
        return int(rr[j] + r0), int(cc[j] + c0)

    def _smooth(
        self, search: SearchGrid, start: Point, goal: Point, cells: list[tuple[int, int]], length: float
    ) -> Plan:
        free = search.free.reshape(search.shape[0] + 2, search.shape[1] + 2)[1:-1, 1:-1]
        pts: list[Point] = [(c + 0.5, r + 0.5) for r, c in cells]
        s, g = self._to_cells(start), self._to_cells(goal)
        # The true start and goal replace their cells' centres when they are in sight of the
        # next point; a snapped start keeps its cell centre as the first waypoint after it.
        pts[0] = s if segment_clear(free, s, pts[min(1, len(pts) - 1)]) else pts[0]
        pts[-1] = g if segment_clear(free, pts[max(len(pts) - 2, 0)], g) else pts[-1]
        pulled = string_pull(free, pts)
        if pulled[0] != s:
            pulled.insert(0, s)
        if pulled[-1] != g:
            pulled.append(g)
        inner = [(self.map.origin_x + x * self.resolution, self.map.origin_y + y * self.resolution) for x, y in pulled]
        # The ends are the caller's own points, exactly (no round trip through cell units).
        world = (tuple(start), *inner[1:-1], tuple(goal))
        return Plan(world, length * self.resolution)

    def _field(self, sid: str) -> tuple[np.ndarray, np.ndarray] | None:
        if sid not in self._fields:
            cell = self._snap(self._static, self.stations[sid])
            if cell is None:
                return None
            # float32 is plenty to rank stations; the path itself follows the exact parents.
            f = self.field_cache.get(cell, with_dist=True)
            self._fields[sid] = (f.dist, f.moves)
        return self._fields[sid]


def _grid_length(cells: list[tuple[int, int]]) -> float:
    """Length in cells of a path of 8-connected cells."""
    diagonal = sum(1 for (r0, c0), (r1, c1) in itertools.pairwise(cells) if r0 != r1 and c0 != c1)
    return (len(cells) - 1 - diagonal) + SQRT2 * diagonal


def scan_hits(pose: tuple[float, float, float], scan: RangeScan) -> np.ndarray:
    """Map-frame points (N x 2) of the rays of ``scan`` that hit something, seen from ``pose`` (x, y, theta)."""
    ranges = np.asarray(scan.ranges, dtype=float)
    angles = pose[2] + scan.angle_min + scan.angle_increment * np.arange(ranges.size)
    hit = ranges < scan.range_max * 0.999
    return np.column_stack((pose[0] + ranges[hit] * np.cos(angles[hit]), pose[1] + ranges[hit] * np.sin(angles[hit])))
