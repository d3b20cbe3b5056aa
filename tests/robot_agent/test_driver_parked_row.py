"""Driving past a row of parked robots in the real pymunk world (in-process, no transport).

Robots docked side by side leave gaps narrower than the follower's margin for things that may move.
The driver must go around the row, not swing between its gaps: that swing cost one task of a 10-robot
run 13 simulated minutes.
"""

from __future__ import annotations

import math

from protocol.messages import Pose
from robot_agent.driver import Driver
from robot_agent.motion import MotionLimits
from robot_agent.planning import Planner
from world_server.bodies import RobotSpec
from world_server.grid import to_occupancy_grid
from world_server.maps import load_map
from world_server.world import World


def _drive_past_the_docks(seconds: float) -> tuple[bool, float, Driver, int]:
    wmap = load_map("paper")
    world = World(wmap, seed=1, obstacles=0)
    for i, (x, y) in enumerate(wmap.stations[0].docks):  # s1's three docks, all taken
        world.add_robot(RobotSpec(id=f"parked{i}"), pose=(x, y, math.pi))
    me = world.add_robot(RobotSpec(id="r1"), pose=(7.0, 5.2, math.pi)).index
    driver = Driver(Planner.from_occupancy_grid(to_occupancy_grid(wmap, True)), MotionLimits())
    driver.go((0.9, 4.5))  # behind the station, past the row of docks
    contacts = 0
    while world.t < seconds:
        x, y, th = world.pose[me]
        step = driver.step(Pose(x=x, y=y, theta=th), tuple(world.vel[me]), world.scan(me), world.t, world.dt)
        if step.arrived or step.failed:
            return step.arrived, world.t, driver, contacts
        world.command("r1", step.v, step.w)
        contacts += sum(e.kind == "collision" for e in world.step())
    return False, world.t, driver, contacts


def test_a_robot_goes_around_a_row_of_parked_robots_instead_of_between_them():
    arrived, t, driver, contacts = _drive_past_the_docks(120.0)
    # About 11 m around the row at up to 0.5 m/s, plus one stop at the first gap it tries.
    assert arrived, f"not there after {t:.0f} s simulated, {driver.replans} replans"
    assert t < 40.0 and driver.replans <= 2, (t, driver.replans)
    assert contacts == 0
