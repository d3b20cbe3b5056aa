"""Draw what a scenario leaves out: stations, robot start poses and task endpoints, from the run's random seed.

Everything is drawn on free cells the robots can reach, from the world's own map (the MAP queryable's
``OccupancyGrid``), so a ROS map with no stations still runs. Reachability is a flood fill over a
coarse working grid (about 0.2 m cells) where a cell is free only if every map cell under it is free
after the obstacles are grown by the robot's radius; generated points also keep ``clearance_m`` from
anything occupied. The same random seed and map give the same layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fleet.run.scenario import Battery, Scenario, ScenarioError
from protocol.messages import OccupancyGrid, Point, StationSite, SubTask
from robot_agent.planning.inflate import inflate

#: Radius the flood fill keeps from obstacles: a robot (0.25 m) plus a margin.
PASSAGE_RADIUS_M = 0.35
#: Working-grid cell size for the flood fill (m).
WORK_CELL_M = 0.2
DOCK_OFFSET_M, DOCK_SPACING_M = 1.5, 1.2


@dataclass
class StationPlan:
    id: str
    pose: tuple[float, float, float]
    docks: list[tuple[float, float]]
    #: Defined by the map (the world already knows it); otherwise written into the world's scenario file.
    in_map: bool


@dataclass
class RobotPlan:
    id: str
    capabilities: list[str]
    max_v: float
    battery: Battery
    start: tuple[float, float, float]


@dataclass
class TaskPlan:
    index: int
    start: tuple[float, float]
    goal: tuple[float, float]
    station: str
    requirements: list[str] = field(default_factory=list)
    priority: int = 0
    subtasks: list[SubTask] = field(default_factory=list)
    release_s: float = 0.0


@dataclass
class Layout:
    stations: list[StationPlan]
    robots: list[RobotPlan]
    tasks: list[TaskPlan]

    def extra_stations(self) -> list[StationPlan]:
        return [s for s in self.stations if not s.in_map]


class Reach:
    """Free, reachable space of one map on a coarse working grid."""

    def __init__(self, grid: OccupancyGrid, clearance_m: float) -> None:
        info = grid.info
        cells = np.frombuffer(grid.data, np.int8).reshape(info.height, info.width)
        blocked = (cells >= 50) | (cells < 0)
        self.k = max(1, round(WORK_CELL_M / info.resolution))
        self.cell = self.k * info.resolution
        self.ox, self.oy = info.origin.x, info.origin.y
        h, w = -(-info.height // self.k), -(-info.width // self.k)
        padded = np.ones((h * self.k, w * self.k), bool)
        padded[: info.height, : info.width] = blocked
        coarse = padded.reshape(h, self.k, w, self.k).any(axis=(1, 3))
        self.passable = ~_grow(coarse, math.ceil(PASSAGE_RADIUS_M / self.cell))
        self.roomy = ~_grow(coarse, math.ceil(max(clearance_m, PASSAGE_RADIUS_M) / self.cell))
        self.component = np.zeros_like(self.passable)

    # Geometry -----------------------------------------------------------------------------------
    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        r, c = int((y - self.oy) // self.cell), int((x - self.ox) // self.cell)
        if 0 <= r < self.passable.shape[0] and 0 <= c < self.passable.shape[1]:
            return r, c
        return None

    def centre(self, r: int, c: int) -> tuple[float, float]:
        return self.ox + (c + 0.5) * self.cell, self.oy + (r + 0.5) * self.cell

    def nearest_passable(self, x: float, y: float) -> tuple[int, int] | None:
        rc = self.cell_of(x, y)
        if rc is not None and self.passable[rc]:
            return rc
        rows, cols = np.nonzero(self.passable)
        if rows.size == 0:
            return None
        r0 = (y - self.oy) / self.cell - 0.5
        c0 = (x - self.ox) / self.cell - 0.5
        i = int(np.argmin((rows - r0) ** 2 + (cols - c0) ** 2))
        if math.hypot(rows[i] - r0, cols[i] - c0) * self.cell > 2.0:  # more than 2 m away: not "at" this point
            return None
        return int(rows[i]), int(cols[i])

    # Components ---------------------------------------------------------------------------------
    def connect_from(self, points: list[tuple[float, float]]) -> None:
        """The reachable space is what can be reached from ``points`` (or the largest free region)."""
        seeds = [rc for rc in (self.nearest_passable(x, y) for x, y in points) if rc is not None]
        if seeds:
            start = np.zeros_like(self.passable)
            for rc in seeds:
                start[rc] = True
            self.component = _flood(start, self.passable)
        else:
            self.component = _largest(self.passable)
        if not self.component.any():
            raise ScenarioError("map: no free space a robot could move in")

    def reachable(self, x: float, y: float) -> bool:
        rc = self.cell_of(x, y)
        return rc is not None and bool(self.component[rc])

    def candidates(self) -> np.ndarray:
        """Centres (N x 2) of reachable cells with room around them, in a fixed order."""
        rows, cols = np.nonzero(self.component & self.roomy)
        if rows.size == 0:
            rows, cols = np.nonzero(self.component)
        return np.stack([self.ox + (cols + 0.5) * self.cell, self.oy + (rows + 0.5) * self.cell], axis=1)


def _grow(mask: np.ndarray, r: int) -> np.ndarray:
    """``mask`` grown by a disc of ``r`` cells (edges count as blocked): the robot's inflation, on a grid
    framed by ``r`` blocked cells."""
    if r <= 0:
        return mask.copy()
    h, w = mask.shape
    framed = np.ones((h + 2 * r, w + 2 * r), bool)
    framed[r : r + h, r : r + w] = mask
    return inflate(framed, r)[r : r + h, r : r + w]


def _flood(start: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Cells of ``free`` 4-connected to ``start``."""
    reach = start & free
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if np.array_equal(grown, reach):
            return reach
        reach = grown


def _largest(free: np.ndarray) -> np.ndarray:
    left, best = free.copy(), np.zeros_like(free)
    while left.sum() > best.sum():
        r, c = np.argwhere(left)[0]
        seed = np.zeros_like(free)
        seed[r, c] = True
        part = _flood(seed, free)
        if part.sum() > best.sum():
            best = part
        left &= ~part
    return best


# The layout -------------------------------------------------------------------------------------------


def layout(sc: Scenario, grid: OccupancyGrid) -> Layout:
    """Stations, robots and tasks of ``sc`` on the map ``grid``, generating what the scenario leaves out."""
    src = sc.source or "scenario"
    rng = np.random.default_rng(sc.seed)
    reach = Reach(grid, sc.generate.clearance_m)
    stations = _stations(sc, grid, reach, rng, src)
    robots = _robots(sc, stations, reach, src)
    tasks = _tasks(sc, stations, reach, rng, src)
    return Layout(stations, robots, tasks)


def _pose3(values: list[float]) -> tuple[float, float, float]:
    return float(values[0]), float(values[1]), float(values[2]) if len(values) > 2 else 0.0


def _dock_row(pose: tuple[float, float, float], n: int) -> list[tuple[float, float]]:
    x, y, th = pose
    fx, fy, nx, ny = math.cos(th), math.sin(th), -math.sin(th), math.cos(th)
    return [
        (x + DOCK_OFFSET_M * fx + (i - (n - 1) / 2) * DOCK_SPACING_M * nx,
         y + DOCK_OFFSET_M * fy + (i - (n - 1) / 2) * DOCK_SPACING_M * ny)
        for i in range(n)
    ]  # fmt: skip


def _site(s: StationSite) -> StationPlan:
    return StationPlan(s.id, (s.pose.x, s.pose.y, s.pose.theta), [(p.x, p.y) for p in s.docks], True)


def _stations(sc: Scenario, grid: OccupancyGrid, reach: Reach, rng, src: str) -> list[StationPlan]:
    """The [[station]] tables, then the map's own stations, then drawn ones, ``sc.stations`` in all."""
    by_id = {s.id: s for s in grid.stations}
    out: list[StationPlan] = []
    for i, spec in enumerate(sc.station):
        if spec.id in by_id:
            raise ScenarioError(
                f"{src}: station[{i}].id: the map already defines station {spec.id!r}; leave it out "
                "(the map's stations are used) or choose another id"
            )
        pose = _pose3(spec.pose)
        out.append(StationPlan(spec.id, pose, _dock_row(pose, spec.docks), False))
    for site in grid.stations:
        if len(out) < sc.stations:
            out.append(_site(site))
    reach.connect_from([(s.pose[0], s.pose[1]) for s in out] + [d for s in out for d in s.docks])
    for i, s in enumerate(out):
        if not reach.reachable(*s.pose[:2]):
            where = f"station[{i}]" if not s.in_map else f"map station {s.id}"
            raise ScenarioError(f"{src}: {where}.pose: ({s.pose[0]:g}, {s.pose[1]:g}) is blocked or unreachable")
    taken = {s.id for s in out}
    n = 1
    while len(out) < sc.stations:
        while f"s{n}" in taken:
            n += 1
        out.append(_draw_station(f"s{n}", out, reach, rng, sc.generate.clearance_m, src))
        taken.add(f"s{n}")
    return out


def _draw_station(sid: str, placed: list[StationPlan], reach: Reach, rng, clearance: float, src: str) -> StationPlan:
    cands = reach.candidates()
    order = rng.permutation(len(cands))
    span = float(np.ptp(cands[:, 0]) + np.ptp(cands[:, 1])) / 2 or 1.0
    # Far from the other stations first; relax the spacing until something fits.
    for spacing in (span / 2, span / 4, span / 8, 2.0, 0.0):
        for i in order[:4000]:
            x, y = (float(v) for v in cands[i])
            if any(math.dist((x, y), s.pose[:2]) < spacing for s in placed):
                continue
            for k in range(8):
                pose = (x, y, k * math.pi / 4)
                docks = _dock_row(pose, 3)
                if all(reach.reachable(*d) and _room(reach, d) for d in docks):
                    return StationPlan(sid, (round(x, 2), round(y, 2), round(pose[2], 4)),
                                       [(round(a, 2), round(b, 2)) for a, b in docks], False)  # fmt: skip
    raise ScenarioError(f"{src}: stations: no room for station {sid} on this map (3 docks in a row in front of it)")


def _room(reach: Reach, p: tuple[float, float]) -> bool:
    rc = reach.cell_of(*p)
    return rc is not None and bool(reach.roomy[rc])


def _robots(sc: Scenario, stations: list[StationPlan], reach: Reach, src: str) -> list[RobotPlan]:
    """The [[robot]] tables, then generated robots r1, r2, ...; starts default to station docks, in turn."""
    specs = list(sc.robot[: sc.robots])
    ids = {r.id for r in specs}
    n = 1
    while len(specs) < sc.robots:
        while f"r{n}" in ids:
            n += 1
        d = sc.robot_defaults
        from fleet.run.scenario import RobotSpec

        specs.append(RobotSpec(id=f"r{n}", capabilities=d.capabilities, max_v=d.max_v, battery=d.battery))
        ids.add(f"r{n}")
    spots = _start_spots(stations, len(specs), reach)
    out = []
    used: list[tuple[float, float]] = []
    for i, spec in enumerate(specs):
        if spec.start is not None:
            start = _pose3(spec.start)
            if not reach.reachable(*start[:2]):
                raise ScenarioError(f"{src}: robot[{i}].start: ({start[0]:g}, {start[1]:g}) is blocked or unreachable")
        else:
            start = next((s for s in spots if all(math.dist(s[:2], u) > 0.7 for u in used)), None)
            if start is None:
                raise ScenarioError(f"{src}: robots: no free start pose left for robot {spec.id}")
        used.append(start[:2])
        out.append(RobotPlan(spec.id, list(spec.capabilities), spec.max_v, spec.battery, start))
    return out


def _start_spots(stations: list[StationPlan], n: int, reach: Reach) -> list[tuple[float, float, float]]:
    """Dock points, station by station in turn, facing their station; then free cells near the stations."""
    spots = []
    for k in range(max((len(s.docks) for s in stations), default=0)):
        for s in stations:
            if k < len(s.docks):
                x, y = s.docks[k]
                spots.append((x, y, round(math.atan2(s.pose[1] - y, s.pose[0] - x), 4)))
    cands = reach.candidates()
    if stations and len(cands):
        for s in stations:
            dist = np.hypot(cands[:, 0] - s.pose[0], cands[:, 1] - s.pose[1])
            for i in np.argsort(dist, kind="stable")[: 40 * n]:
                spots.append((round(float(cands[i, 0]), 2), round(float(cands[i, 1]), 2), 0.0))
    else:
        spots += [(round(float(x), 2), round(float(y), 2), 0.0) for x, y in cands[: 40 * n]]
    return spots


def _tasks(sc: Scenario, stations: list[StationPlan], reach: Reach, rng, src: str) -> list[TaskPlan]:
    """The [[task]] tables, then ``robots x tasks_per_robot`` drawn ones (start and goal reachable)."""
    out = []
    for i, spec in enumerate(sc.task):
        for name in ("start", "goal"):
            x, y = getattr(spec, name)
            if not reach.reachable(x, y):
                raise ScenarioError(f"{src}: task[{i}].{name}: ({x:g}, {y:g}) is blocked or unreachable")
        start, goal = (float(spec.start[0]), float(spec.start[1])), (float(spec.goal[0]), float(spec.goal[1]))
        station = spec.station or _nearest(stations, start)
        out.append(TaskPlan(i, start, goal, station, list(spec.requirements), spec.priority, list(spec.subtasks),
                            spec.release_s))  # fmt: skip
    cands = reach.candidates()
    n_gen = sc.robots * sc.tasks_per_robot
    for j in range(n_gen):
        start, goal = _draw_pair(cands, rng, sc.generate.min_task_m, src)
        release = round(j * sc.generate.release_every_s, 3)
        out.append(TaskPlan(len(out), start, goal, _nearest(stations, start), release_s=release))
    return out


def _draw_pair(cands: np.ndarray, rng, min_len: float, src: str) -> tuple[tuple[float, float], tuple[float, float]]:
    for _ in range(2000):
        a, b = rng.integers(0, len(cands), size=2)
        p, q = cands[a], cands[b]
        if math.dist(p, q) >= min_len:
            return (round(float(p[0]), 2), round(float(p[1]), 2)), (round(float(q[0]), 2), round(float(q[1]), 2))
    raise ScenarioError(f"{src}: generate.min_task_m: no two reachable points {min_len:g} m apart on this map")


def _nearest(stations: list[StationPlan], p: tuple[float, float]) -> str:
    if not stations:
        raise ScenarioError("stations: a run needs at least one station to submit its tasks to")
    return min(stations, key=lambda s: (math.dist(s.pose[:2], p), s.id)).id


def point(p: tuple[float, float]) -> Point:
    return Point(x=p[0], y=p[1])
