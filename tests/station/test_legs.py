"""The task's own legs: the station's (``station.legs``) against the robot's planner on the same map, and a
robot's bids off them: one distance field from its position for any number of announcements, the same BID
(within the legs' differences) as when it plans every leg itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol import codec
from protocol.messages import (
    DEFAULT_PLAN_INFLATION_M,
    AuctionAnnouncement,
    OccupancyGrid,
    Point,
    TaskHeader,
    TaskLegs,
)
from robot_agent.planning import Planner
from robot_agent.robot_cid import RobotCID
from station.legs import LegPlanner
from world_server.grid import to_occupancy_grid
from world_server.maps import load_map


@pytest.fixture(scope="module")
def paper() -> OccupancyGrid:
    return to_occupancy_grid(load_map("paper"))


@pytest.fixture(scope="module")
def robot_planner(paper) -> Planner:
    planner = Planner.from_occupancy_grid(paper, robot_radius=0.25, margin=DEFAULT_PLAN_INFLATION_M - 0.25)
    planner.warm()
    return planner


def _pairs(planner: Planner, n: int, seed: int = 5):
    rng = np.random.default_rng(seed)
    free = np.argwhere(~planner.static_blocked)
    return [tuple(planner.map.center_of(*free[rng.integers(len(free))]) for _ in range(2)) for _ in range(n)]


def _header(i: int, a, b) -> TaskHeader:
    return TaskHeader(
        id=f"s1-{i:04d}", auctioneer="s1", owner_station="s1", start=Point(x=a[0], y=a[1]), goal=Point(x=b[0], y=b[1])
    )


def test_station_legs_agree_with_the_robots_planner(paper, robot_planner):
    legs = LegPlanner(paper)
    assert np.array_equal(legs.free2d, ~robot_planner.static_blocked), "both grow the same map the same way"
    dd, dn = [], []
    for i, (a, b) in enumerate(_pairs(robot_planner, 12)):
        got = legs.legs(_header(i, a, b))
        est = robot_planner.estimate(a, b)
        home = robot_planner.nearest_station(b)
        assert got.task is not None and est is not None
        dd.append(got.task.d / est.d - 1)
        dn.append(got.task.np - est.np)
        assert got.station == home.station
        assert got.home.d == pytest.approx(home.plan.d, rel=0.06)
        assert abs(got.home.np - home.plan.np) <= 2
        assert (got.inflation_m, got.resolution_m) == (DEFAULT_PLAN_INFLATION_M, 0.1)
    assert -0.01 <= np.mean(dd) <= 0.02 and max(dd) <= 0.05, dd
    assert max(map(abs, dn)) <= 2, dn


def test_no_path_gives_none_and_legs_ride_the_announcement(paper):
    legs = LegPlanner(paper)
    inside_wall = (-100.0, -100.0)  # off the map
    got = legs.legs(_header(1, inside_wall, (1.0, 1.0)))
    assert got.task is None
    ann = AuctionAnnouncement(auction_id="s1-0001/r1", round=1, auctioneer="s1", task=_header(1, (0, 0), (1, 1)),
                              deadline=1.0, legs=got)  # fmt: skip
    back = codec.decode(codec.encode(ann), AuctionAnnouncement)
    assert back.legs == got
    old = codec.decode(codec.encode(AuctionAnnouncement(**{**_fields(ann), "legs": None})), AuctionAnnouncement)
    assert old.legs is None


def _fields(msg) -> dict:
    return {f: getattr(msg, f) for f in msg.__struct_fields__}


def test_a_robot_bids_on_many_announcements_off_one_field(paper, robot_planner):
    """Fifteen announcements with their legs: the robot computes one field (its own position) and no task
    start's field, and each BID is within a few per cent of the one it makes planning every leg itself."""
    legs = LegPlanner(paper)
    pairs = _pairs(robot_planner, 16, seed=9)
    robot, tasks = pairs[0][0], pairs[1:]
    announced = RobotCID(robot_planner, default_speed=0.3)
    fields_before, own_before = robot_planner.field_cache.computed, robot_planner.own_fields
    with_legs = [
        announced.bid(robot, 90.0, a, b, (), legs=legs.legs(_header(i, a, b))) for i, (a, b) in enumerate(tasks)
    ]
    assert robot_planner.field_cache.computed == fields_before, "no task start's field was computed"
    assert robot_planner.own_fields - own_before <= 1, "one field from the robot's position for all of them"
    alone = RobotCID(robot_planner, default_speed=0.3)
    planned = [alone.bid(robot, 90.0, a, b, ()) for a, b in tasks]
    for x, y in zip(with_legs, planned, strict=True):
        assert math.isfinite(x.value) == math.isfinite(y.value)
        if math.isfinite(x.value):
            assert x.value == pytest.approx(y.value, rel=0.15), (x, y)
            assert x.evaluations[0] == y.evaluations[0], "the robot's own leg is the same either way"


def test_legs_for_another_robot_size_are_ignored(paper, robot_planner):
    (a, b), = _pairs(robot_planner, 1, seed=3)  # fmt: skip
    cid = RobotCID(robot_planner, default_speed=0.3)
    wrong = TaskLegs(task=None, home=None, station="", inflation_m=0.6)
    assert math.isfinite(cid.bid((a[0], a[1]), 90.0, a, b, (), legs=wrong).value)  # planned itself, not "no path"
    assert not math.isfinite(cid.bid((a[0], a[1]), 90.0, a, b, (), legs=TaskLegs(task=None)).value)
