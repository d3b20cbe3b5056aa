"""The intake's reachability rule (station/reach.py) is ``btfleet run``'s (fleet/run/generate.py), on real maps."""

from __future__ import annotations

import numpy as np
import pytest

from fleet.run.generate import Reach as RunReach
from protocol.messages import MapInfo, OccupancyGrid, Point, Pose, StationSite, TaskSubmission
from station.intake import Area, IntakeError, check
from station.reach import Reach
from world_server.grid import to_occupancy_grid
from world_server.maps import load_map


def _seeds(grid: OccupancyGrid) -> list[tuple[float, float]]:
    return [(s.pose.x, s.pose.y) for s in grid.stations] + [(d.x, d.y) for s in grid.stations for d in s.docks]


@pytest.mark.parametrize("name", ["paper", "warehouse", "office"])
def test_the_station_and_btfleet_run_agree_on_every_cell_of_the_built_in_maps(name):
    grid = to_occupancy_grid(load_map(name))
    mine = Reach(grid, _seeds(grid))
    theirs = RunReach(grid, clearance_m=0.8)
    theirs.connect_from(_seeds(grid))
    assert np.array_equal(mine.passable, theirs.passable)
    assert np.array_equal(mine.component, theirs.component)
    assert mine.component.sum() > 1000, "the maps have room to work in"


def test_a_goal_on_the_edge_of_a_block_is_refused_and_one_half_a_metre_off_is_accepted():
    area = Area.from_grid(to_occupancy_grid(load_map("paper")))
    edge = TaskSubmission(start=Point(x=10, y=5), goal=Point(x=25, y=10))  # the top edge of block 22..26 x 6..10
    with pytest.raises(IntakeError, match=r"goal \(25, 10\) is blocked or unreachable on map 'paper'") as err:
        check(edge, area)
    assert err.value.field == "goal" and "a robot stops short" in str(err.value)
    check(TaskSubmission(start=Point(x=10, y=5), goal=Point(x=25, y=10.6)), area)


def test_a_free_point_cut_off_from_the_stations_is_unreachable():
    cells = np.zeros((40, 40), np.int8)
    cells[10:30, 10] = cells[10:30, 29] = cells[10, 10:30] = cells[29, 10:30] = 100  # a closed room
    grid = OccupancyGrid(
        info=MapInfo(name="room", resolution=0.2, width=40, height=40, origin=Pose(x=0, y=0)),
        data=cells.tobytes(),
        stations=[StationSite(id="s1", pose=Pose(x=1, y=1))],
    )
    area = Area.from_grid(grid)
    inside = TaskSubmission(start=Point(x=1, y=1), goal=Point(x=4, y=4))
    with pytest.raises(IntakeError, match=r"goal \(4, 4\) is blocked or unreachable on map 'room': no path"):
        check(inside, area)
    check(TaskSubmission(start=Point(x=1, y=1), goal=Point(x=7, y=1)), area)
