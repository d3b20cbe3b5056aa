"""A real robot process drives tasks in a real lockstep world: around a block, across `paper` and the
warehouse, past a dynamic obstacle."""

from __future__ import annotations

import math

import pytest

from protocol.messages import BidKind
from tests.robot_agent.conftest import WAREHOUSE
from tests.robot_agent.helpers import closest_obstacle_gap

pytestmark = pytest.mark.e2e


def _run_task(s, observer, robot: str, start, goal, timeout: float = 60.0):
    task = s.task(start, goal)
    bid = s.assign(task, robot)
    assert bid.kind == BidKind.BID and math.isfinite(bid.value) and len(bid.evaluations) == 3, bid
    done = s.wait_completed(task.header.id, timeout)
    state = observer.wait(lambda: observer.others.get(robot), 5, f"{robot}'s state")
    return done, state


def test_drives_around_the_block_in_the_hall(start_world, start_robot, station, observer):
    start_world()
    s = station()
    start_robot("r1", "--spawn", "4,4,0")
    done, _ = _run_task(s, observer, "r1", (4.0, 4.0), (20.0, 4.0))
    observer.poll(0.2)
    state = observer.others["r1"]
    assert math.dist((state.pose.x, state.pose.y), (20.0, 4.0)) < 0.6  # it may have turned back home
    assert state.collisions.wall == 0 and state.collisions.obstacle == 0
    # The block is 2 m wide and 4 m tall in the middle: the straight line is 16 m, around it more.
    assert done.distance_m > 16.0
    assert done.dT_actual_min > 0 and done.body and all(s.done for s in done.body)


def test_drives_around_wall_a_on_paper(start_world, start_robot, station, observer):
    start_world("--obstacles", "0", map_="paper")
    s = station()
    start_robot("r1", "--spawn", "32,13,1.57")
    done, state = _run_task(s, observer, "r1", (32.0, 13.0), (32.0, 20.0), timeout=60)
    # Wall A (y 16-16.6) ends at x = 36: the way round is about 12 m, the straight line 7 m.
    assert done.distance_m > 10.0
    assert state.collisions.wall == 0


def test_drives_between_shelves_in_the_warehouse(start_world, start_robot, station, observer, tmp_path):
    scenario = tmp_path / "warehouse.toml"
    scenario.write_text(
        f'base = "{WAREHOUSE}"\nstations = [{{ id = "s1", pose = [-9.0, 0.0, 0.0], docks = 2 }}]\n'
        "[sensors]\nrays = 72\n"
    )
    start_world(map_=scenario)
    s = station()
    start_robot("r1", "--spawn", "-5.1,-18,0")
    done, state = _run_task(s, observer, "r1", (-5.1, -18.0), (2.4, -18.0), timeout=90)
    # A shelf row stands between them: around its end is about 12.6 m, straight across 7.5 m.
    assert done.distance_m > 11.0
    assert state.collisions.wall == 0


def test_avoids_dynamic_obstacles_crossing_its_way(start_world, start_robot, station, observer):
    start_world("--obstacles", "2", "--seed", "1")
    s = station()
    start_robot("r1", "--spawn", "4,4,0")
    task = s.task((4.0, 4.0), (20.0, 4.0))
    s.assign(task, "r1")
    closest, finished = closest_obstacle_gap(s, observer, task.header.id, "r1", limit_s=200)
    assert finished, "the robot did not finish within 200 simulated seconds"
    observer.poll(0.2)
    state = observer.others["r1"]
    assert closest < 1.5, f"no obstacle came near the robot (closest gap {closest:.2f} m): nothing was avoided"
    # People do not avoid robots: one may still walk into a robot that has no room left (docs/robot.md).
    assert state.collisions.obstacle <= 1, state.collisions
    assert state.collisions.wall == 0
