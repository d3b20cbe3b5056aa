"""Planner: inflation, smoothing stays collision-free, maps, dynamic blocks and replanning, stations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.messages import MapInfo, OccupancyGrid, Pose, RangeScan, StationSite
from robot_agent.planning import GridMap, Planner, load_ros_map
from robot_agent.planning.inflate import disk_offsets, inflate
from tests.conftest import REPO
from tests.robot_agent.planning.grids import dense_clear, random_boxes

MAPS = REPO.parent / "shared" / "maps"  # Nav2's real maps, beside the checkout (CI has them too)


def test_inflate_single_cell_is_a_disk():
    g = np.zeros((11, 11), dtype=bool)
    g[5, 5] = True
    out = inflate(g, 2.0)
    assert out.sum() == len(disk_offsets(2.0)) == 13
    assert out[5, 3] and out[3, 5] and out[6, 6] and not out[3, 3]


@pytest.mark.parametrize("radius", [0.0, 1.0, 1.5, 2.5, 3.2])
def test_inflate_matches_brute_force(radius):
    rng = np.random.default_rng(int(radius * 10))
    g = rng.random((20, 23)) < 0.05
    out = inflate(g, radius)
    ref = np.zeros_like(g)
    for r, c in np.argwhere(g):
        for dr, dc in disk_offsets(radius):
            if 0 <= r + dr < 20 and 0 <= c + dc < 23:
                ref[r + dr, c + dc] = True
    assert (out == (ref | g)).all()


def test_planner_inflates_by_radius_plus_margin():
    g = np.zeros((50, 50), dtype=bool)
    g[25, 25] = True
    p = Planner(GridMap(g, 0.1), robot_radius=0.25, margin=0.1)
    assert p.static_blocked[25, 25 + 3] and not p.static_blocked[25, 25 + 4]
    assert p.static_blocked.sum() == len(disk_offsets(3.5))


def test_open_space_plan_is_one_straight_segment():
    p = Planner(GridMap(np.zeros((100, 100), dtype=bool), 0.1), robot_radius=0.2, margin=0.0)
    plan = p.plan((1.03, 1.07), (8.91, 6.22))
    assert plan.np == 1
    assert plan.waypoints[0] == (1.03, 1.07) and plan.waypoints[-1] == (8.91, 6.22)
    assert plan.d == pytest.approx(math.dist((1.03, 1.07), (8.91, 6.22)))


def test_plan_around_wall_has_corner_waypoint():
    g = np.zeros((100, 100), dtype=bool)
    g[0:80, 50] = True  # wall from the bottom, open at the top
    p = Planner(GridMap(g, 0.1), robot_radius=0.2, margin=0.1)
    plan = p.plan((2.0, 2.0), (8.0, 2.0))
    assert plan.np >= 2
    # Goes over the wall's end (y = 8 m) plus the inflation.
    assert max(y for _, y in plan.waypoints) >= 8.0 + 0.3
    assert plan.d > 2 * math.dist((2.0, 2.0), (5.0, 8.3)) * 0.99
    assert plan.d <= plan.grid_length + 1e-9
    assert dense_clear(p.static_blocked, 0.1, plan.waypoints)


@pytest.mark.parametrize("seed", range(8))
def test_smoothing_keeps_paths_collision_free(seed):
    rng = np.random.default_rng(seed)
    p = Planner(GridMap(random_boxes(rng), 0.1, -7.0, 3.0), robot_radius=0.2, margin=0.1)
    free = np.argwhere(~p.static_blocked)
    planned = 0
    for _ in range(10):
        a, b = (p.map.center_of(*free[i]) for i in rng.integers(len(free), size=2))
        a = (a[0] + rng.uniform(-0.04, 0.04), a[1] + rng.uniform(-0.04, 0.04))
        plan = p.plan(a, b)
        if plan is None:
            continue
        planned += 1
        assert plan.waypoints[0] == a and plan.waypoints[-1] == b
        assert dense_clear(p.static_blocked, 0.1, plan.waypoints, (-7.0, 3.0))
        assert plan.d <= plan.grid_length + 0.1 * math.sqrt(2)  # ends may move within their cells
        assert plan.d >= math.dist(a, b) - 1e-9
        assert plan.np == len(plan.waypoints) - 1
    assert planned >= 5


def test_start_in_inflation_band_is_snapped():
    g = np.zeros((60, 60), dtype=bool)
    g[:, 30] = True
    g[59, 30] = False
    p = Planner(GridMap(g, 0.1), robot_radius=0.25, margin=0.1, snap_radius=0.6)
    start = (2.85, 1.0)  # 0.2 m from the wall: inside the 0.35 m band
    assert not p.is_free(start)
    plan = p.plan(start, (1.0, 1.0))
    assert plan is not None and plan.waypoints[0] == start
    assert p.plan((3.05, 1.0), (1.0, 1.0)) is not None  # inside the wall: the nearest free cell is 0.4 m away
    strict = Planner(GridMap(g, 0.1), robot_radius=0.25, margin=0.1, snap_radius=0.2)
    assert strict.plan((3.05, 1.0), (1.0, 1.0)) is None  # ... beyond a 0.2 m snap radius
    assert p.plan((100.0, 1.0), (1.0, 1.0)) is None  # off the map


def test_dynamic_block_forces_replan_and_clear_restores():
    g = np.zeros((60, 100), dtype=bool)
    g[25:45, 30:70] = True  # an island: two ways around, the lower one shorter
    p = Planner(GridMap(g, 0.1), robot_radius=0.2, margin=0.05)
    a, b = (1.0, 3.0), (9.0, 3.0)
    first = p.plan(a, b)
    assert first is not None and max(y for _, y in first.waypoints[1:-1]) < 2.5
    assert p.path_clear(first.waypoints)
    # Something stands in the lower corridor: mark it from a scan.
    scan = RangeScan(angle_min=-0.1, angle_increment=0.01, range_max=5.0, ranges=[1.0] * 21)
    added = p.block_scan((5.0, 0.0, math.pi / 2), scan, radius=1.5)
    assert added > 0
    assert not p.path_clear(first.waypoints)
    second = p.plan(a, b)
    assert second is not None and min(y for _, y in second.waypoints[1:-1]) > 4.5
    assert dense_clear(p.static_blocked | p.dynamic_blocked, 0.1, second.waypoints)
    # Estimates for bids ignore dynamic blocks.
    assert p.plan(a, b, dynamic=False).d == pytest.approx(first.d)
    p.clear_dynamic()
    assert p.plan(a, b).d == pytest.approx(first.d)


def test_nearest_station_by_path_not_straight_line():
    g = np.zeros((100, 100), dtype=bool)
    g[0:95, 50] = True  # long wall; near station "w" is behind it
    stations = {"w": (6.0, 1.0), "e": (1.0, 9.0)}
    p = Planner(GridMap(g, 0.1), robot_radius=0.2, margin=0.05, stations=stations)
    here = (4.0, 1.0)
    got = p.nearest_station(here)
    assert got.station == "e"
    assert got.plan.waypoints[0] == here and got.plan.waypoints[-1] == stations["e"]
    direct = p.plan(here, stations["e"])
    assert got.plan.grid_length == pytest.approx(direct.grid_length)
    assert dense_clear(p.static_blocked, 0.1, got.plan.waypoints)


def test_from_occupancy_grid_message_and_errors():
    occ = np.zeros((30, 40), dtype=np.int8)
    occ[10, :35] = 100
    occ[0, 0] = -1
    info = MapInfo(name="t", resolution=0.1, width=40, height=30, origin=Pose(x=-2.0, y=-1.0))
    msg = OccupancyGrid(info=info, data=occ.tobytes(), stations=[StationSite(id="s1", pose=Pose(x=-1.5, y=1.5))])
    p = Planner.from_occupancy_grid(msg, robot_radius=0.1, margin=0.0)
    assert p.map.blocked[10, 5] and p.map.blocked[0, 0] and not p.map.blocked[5, 5]
    assert p.stations == {"s1": (-1.5, 1.5)}
    plan = p.plan((-1.5, -0.5), (-1.5, 1.5))
    assert plan is not None and max(x for x, _ in plan.waypoints) > 1.4  # around the wall's open end
    bad = OccupancyGrid(info=info, data=b"\x00" * 10)
    with pytest.raises(ValueError, match="expected width\\*height"):
        Planner.from_occupancy_grid(bad)


def test_resample_is_conservative():
    g = np.zeros((30, 30), dtype=bool)
    g[14, 17] = True
    coarse = GridMap(g, 0.03).resampled(0.1)
    assert coarse.shape == (9, 9)
    assert coarse.blocked.sum() in (1, 2, 4)
    assert coarse.blocked[math.floor(14 * 0.03 / 0.1), math.floor(17 * 0.03 / 0.1)]


def test_ros_map_loader(tmp_path):
    img = np.full((4, 5), 254, dtype=np.uint8)
    img[0, 0] = 0  # top-left pixel occupied
    img[3, 4] = 205  # bottom-right unknown
    (tmp_path / "m.pgm").write_bytes(b"P5\n# c\n5 4\n255\n" + img.tobytes())
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.5\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n")
    m = load_ros_map(tmp_path / "m.yaml")
    assert m.shape == (4, 5) and m.resolution == 0.5 and (m.origin_x, m.origin_y) == (-1.0, 2.0)
    assert m.blocked[3, 0] and m.blocked[0, 4] and m.blocked.sum() == 2
    (tmp_path / "bad.yaml").write_text("resolution: 0.5\n")
    with pytest.raises(ValueError, match="needs image"):
        load_ros_map(tmp_path / "bad.yaml")


def test_warehouse_map_plans():
    m = load_ros_map(MAPS / "warehouse.yaml")
    assert m.shape == (1674, 1006) and m.resolution == pytest.approx(0.03)
    p = Planner(m, robot_radius=0.25, margin=0.1)
    assert p.resolution == pytest.approx(0.1)
    free = np.argwhere(~p.static_blocked)
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b = (p.map.center_of(*free[i]) for i in rng.integers(len(free), size=2))
        plan = p.plan(a, b)
        if plan is not None:
            assert dense_clear(p.static_blocked, 0.1, plan.waypoints, (m.origin_x, m.origin_y))
