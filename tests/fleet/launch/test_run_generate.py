"""Layouts drawn on a ROS map that defines no stations, from the map a real world process serves."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from fleet.run import generate, scenario
from fleet.run.scenario import ScenarioError
from protocol import keys
from protocol.keys import WORLD_ID
from protocol.messages import MapRequest, OccupancyGrid
from tests.conftest import btfleet_cmd, read_line_with
from tests.fleet.launch.runhelpers import maps_dir


@pytest.fixture
def depot_grid(router_endpoint, fleet, spawn, make_node) -> OccupancyGrid:
    world = spawn(btfleet_cmd("world", "--fleet", fleet, "--connect", router_endpoint, "--map",
                              str(maps_dir() / "depot.yaml"), "--lockstep"))  # fmt: skip
    read_line_with(world, "world ready", timeout=30)
    node = make_node()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:  # the queryable reaches the router a moment after "world ready"
        answers = [
            a for a in node.query(keys.MAP, WORLD_ID, MapRequest(), role="world") if isinstance(a, OccupancyGrid)
        ]
        if answers:
            return answers[0]
        time.sleep(0.1)
    pytest.fail("the world's map queryable never answered")


def _cells(grid: OccupancyGrid) -> np.ndarray:
    return np.frombuffer(grid.data, np.int8).reshape(grid.info.height, grid.info.width)


def _free_around(grid: OccupancyGrid, x: float, y: float, radius: float) -> bool:
    """Every map cell within ``radius`` of (x, y) is free."""
    cells, res, o = _cells(grid), grid.info.resolution, grid.info.origin
    r = math.ceil(radius / res)
    row, col = int((y - o.y) / res), int((x - o.x) / res)
    patch = cells[max(0, row - r) : row + r + 1, max(0, col - r) : col + r + 1]
    return patch.size > 0 and bool((patch == 0).all())


def test_ros_map_gets_stations_starts_and_tasks_on_free_reachable_cells(depot_grid: OccupancyGrid):
    assert depot_grid.stations == []  # a ROS map: nothing but cells
    sc = scenario.parse({"map": str(maps_dir() / "depot.yaml"), "robots": 4, "stations": 2, "tasks_per_robot": 3,
                         "seed": 11})  # fmt: skip
    lay = generate.layout(sc, depot_grid)
    assert [s.id for s in lay.stations] == ["s1", "s2"] and all(not s.in_map for s in lay.stations)
    assert [r.id for r in lay.robots] == ["r1", "r2", "r3", "r4"]
    assert len(lay.tasks) == 12
    reach = generate.Reach(depot_grid, 0.8)
    reach.connect_from([lay.stations[0].pose[:2]])
    points = [s.pose[:2] for s in lay.stations] + [d for s in lay.stations for d in s.docks]
    points += [r.start[:2] for r in lay.robots] + [p for t in lay.tasks for p in (t.start, t.goal)]
    for p in points:
        assert _free_around(depot_grid, *p, radius=0.35), p
        assert reach.reachable(*p), p  # one connected region: every robot can reach every point
    assert all(math.dist(t.start, t.goal) >= sc.generate.min_task_m for t in lay.tasks)
    starts = [r.start[:2] for r in lay.robots]
    assert min(math.dist(a, b) for i, a in enumerate(starts) for b in starts[i + 1 :]) > 0.7
    assert math.dist(lay.stations[0].pose[:2], lay.stations[1].pose[:2]) > 5.0
    for t in lay.tasks:  # each task goes to the station nearest its start
        assert t.station == min(lay.stations, key=lambda s: math.dist(s.pose[:2], t.start)).id


def test_same_seed_same_layout_other_seed_other_tasks(depot_grid: OccupancyGrid):
    sc = scenario.parse({"map": str(maps_dir() / "depot.yaml"), "seed": 3})
    a, b = generate.layout(sc, depot_grid), generate.layout(sc, depot_grid)
    c = generate.layout(msgspec_replace(sc, seed=4), depot_grid)
    assert [(t.start, t.goal) for t in a.tasks] == [(t.start, t.goal) for t in b.tasks]
    assert [s.pose for s in a.stations] == [s.pose for s in b.stations]
    assert [(t.start, t.goal) for t in a.tasks] != [(t.start, t.goal) for t in c.tasks]


def test_unreachable_task_point_is_refused_naming_it(depot_grid: OccupancyGrid):
    cells, res, o = _cells(depot_grid), depot_grid.info.resolution, depot_grid.info.origin
    row, col = np.argwhere(cells == 100)[len(np.argwhere(cells == 100)) // 2]
    x, y = float(o.x + (col + 0.5) * res), float(o.y + (row + 0.5) * res)
    sc = scenario.parse({"map": str(maps_dir() / "depot.yaml"),
                         "task": [{"start": [x, y], "goal": [x, y]}]})  # fmt: skip
    with pytest.raises(ScenarioError, match=r"task\[0\]\.start: .* is blocked or unreachable"):
        generate.layout(sc, depot_grid)


def msgspec_replace(sc, **changes):
    import msgspec

    return msgspec.structs.replace(sc, **changes)
