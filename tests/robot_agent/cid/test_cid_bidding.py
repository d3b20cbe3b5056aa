"""Bids and continue/return checks against hand-computed values from the seed's formulas.

The model is hand-set (one linear layer on raw inputs): dT = 0.1 d + 0.2 np + 0.01 B and
dB = 0.5 d + 1.0 np, and the planner runs on an open map, so every leg is one straight segment.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol import codec
from protocol.messages import Bid, BidKind, Pose
from robot_agent.cid.bidding import average_speed, can_reach, can_return, compute_bid, evaluate_leg
from robot_agent.cid.inference import CIDModel
from robot_agent.planning import GridMap, Planner


@pytest.fixture
def model() -> CIDModel:
    w = np.array([[0.1, 0.2, 0.01, 0.0], [0.5, 1.0, 0.0, 0.0]])
    z2, o2, z4, o4 = np.zeros(2), np.ones(2), np.zeros(4), np.ones(4)
    return CIDModel("paper", "linear", "raw", (w,), (z2,), z4, o4, z2, o2)


@pytest.fixture
def planner() -> Planner:
    g = np.zeros((120, 120), dtype=bool)
    return Planner(GridMap(g, 0.1), robot_radius=0.2, margin=0.05, stations={"s1": (1.0, 9.0), "s2": (11.0, 1.0)})


def test_bid_matches_hand_computation(model, planner):
    got = compute_bid(model, planner, position=(1.0, 1.0), battery=50.0, speed=0.3, start=(4.0, 5.0), goal=(4.0, 9.0))
    # Leg 1: d = 5, B = 50:   dT = 0.5 + 0.2 + 0.5   = 1.2,   dB = 2.5 + 1 = 3.5, FB = 46.5
    # Leg 2: d = 4, B = 46.5: dT = 0.4 + 0.2 + 0.465 = 1.065, dB = 2 + 1   = 3,   FB = 43.5
    # Leg 3: d = 3 to s1 (s2 is 10.6 m away), B = 43.5: dT = 0.3 + 0.2 + 0.435 = 0.935, dB = 2.5
    assert [leg.d for leg in got.legs] == pytest.approx([5.0, 4.0, 3.0])
    assert [leg.np for leg in got.legs] == [1, 1, 1]
    assert [leg.battery_in for leg in got.legs] == pytest.approx([50.0, 46.5, 43.5])
    assert [(e.dT, e.dB) for e in got.evaluations] == [
        pytest.approx((1.2, 3.5)),
        pytest.approx((1.065, 3.0)),
        pytest.approx((0.935, 2.5)),
    ]
    assert got.dT == pytest.approx(3.2) and got.dB == pytest.approx(9.0)
    assert got.value == pytest.approx(9.0 * 3.2)
    assert got.kind is BidKind.BID and got.station == "s1" and got.reason == ""


def test_negative_final_battery_makes_dB_and_bid_infinite(model, planner):
    # Same task with B = 8: FB after the legs is 4.5, 1.5, then 1.5 - 2.5 < 0.
    got = compute_bid(model, planner, position=(1.0, 1.0), battery=8.0, speed=0.3, start=(4.0, 5.0), goal=(4.0, 9.0))
    assert got.legs[0].dB == pytest.approx(3.5) and got.legs[1].dB == pytest.approx(3.0)
    assert got.legs[2].dB == math.inf
    assert got.dB == math.inf and got.value == math.inf
    assert got.kind is BidKind.CANNOT and "to_station" in got.reason
    # Running out on the first leg makes every later leg infinite too.
    early = compute_bid(model, planner, position=(1.0, 1.0), battery=3.0, speed=0.3, start=(4.0, 5.0), goal=(4.0, 9.0))
    assert [leg.dB for leg in early.legs] == [math.inf] * 3 and "to_start" in early.reason


def test_unmet_requirements_make_bid_infinite(model, planner):
    args = dict(position=(1.0, 1.0), battery=90.0, speed=0.3, start=(4.0, 5.0), goal=(4.0, 9.0))
    got = compute_bid(model, planner, requirements=["lift", "gripper"], capabilities=["gripper"], **args)
    assert got.value == math.inf and got.kind is BidKind.CANNOT and got.reason == "unmet requirements: lift"
    ok = compute_bid(model, planner, requirements=["lift"], capabilities=["lift", "gripper"], **args)
    assert math.isfinite(ok.value)


def test_unreachable_task_cannot_be_bid(model):
    g = np.zeros((100, 100), dtype=bool)
    g[:, 50] = True
    p = Planner(GridMap(g, 0.1), robot_radius=0.2, margin=0.05, stations={"s1": (1.0, 1.0)})
    got = compute_bid(model, p, position=(1.0, 1.0), battery=90.0, speed=0.3, start=(8.0, 5.0), goal=(9.0, 5.0))
    assert got.value == math.inf and got.kind is BidKind.CANNOT and "task start" in got.reason


def test_bid_result_fits_the_protocol_bid(model, planner):
    for battery in (50.0, 8.0):
        r = compute_bid(model, planner, position=(1.0, 1.0), battery=battery, speed=0.3, start=(4, 5), goal=(4, 9))
        bid = Bid(
            auction_id="s1-0001", round=0, robot="r1", kind=r.kind, value=r.value, evaluations=r.evaluations,
            pose=Pose(x=1.0, y=1.0), battery_pct=battery, reason=r.reason,
        )  # fmt: skip
        back = codec.decode(codec.encode(bid), Bid)
        assert back.value == r.value and back.kind == r.kind and len(back.evaluations) == 3


def test_continue_and_return_check_fb_positive(model, planner):
    # d = 5 from (1, 1) to (4, 5): dB = 3.5. FB > 0 is required, so exactly 3.5 % is not enough.
    assert can_reach(model, planner, position=(1.0, 1.0), target=(4.0, 5.0), battery=3.6, speed=0.2).ok
    at_zero = can_reach(model, planner, position=(1.0, 1.0), target=(4.0, 5.0), battery=3.5, speed=0.2)
    assert not at_zero.ok and at_zero.final_battery == pytest.approx(0.0)
    home = can_return(model, planner, position=(4.0, 9.0), battery=3.0, speed=0.2)  # s1 is 3 m away: dB 2.5
    assert home.ok and home.final_battery == pytest.approx(0.5)
    assert not can_return(model, planner, position=(4.0, 9.0), battery=2.4, speed=0.2).ok


def test_leg_rule_and_speed_helpers(model):
    leg = evaluate_leg(model, "x", 10.0, 2, 20.0, 0.3)
    assert (leg.dT, leg.dB, leg.final_battery) == pytest.approx((1.0 + 0.4 + 0.2, 7.0, 13.0))
    assert evaluate_leg(model, "x", 10.0, 2, 6.0, 0.3).dB == math.inf
    assert average_speed(30.0, 100.0, 0.2) == pytest.approx(0.3)
    assert average_speed(0.0, 0.0, 0.2) == 0.2


def test_a_bid_asks_can_continue_at_the_start_when_given_the_cruising_speed():
    """A robot must not win a task its own CanContinue would give up at once (a bid/continue loop)."""
    from robot_agent.robot_cid import RobotCID

    g = np.zeros((100, 450), dtype=bool)  # 45 m x 10 m, open
    cid = RobotCID(Planner(GridMap(g, 0.1), robot_radius=0.2, margin=0.05, stations={"s1": (1.0, 5.0)}))
    # 19 m to the start, 20 m of task, 39 m back: about 2.6 min and 13 % at the last task's 0.5 m/s.
    args = ((1.0, 5.0), 20.0, (20.0, 5.0), (40.0, 5.0), [])
    assert cid.bid(*args).kind is BidKind.BID
    assert cid.bid(*args, continue_speed=0.5).kind is BidKind.BID
    # Driving at 0.1 m/s, the 39 m to the goal take 6.5 min and about 32 %: more than the 20 % left.
    slow = cid.bid(*args, continue_speed=0.1)
    assert slow.kind is BidKind.CANNOT and slow.reason.startswith("CanContinue would fail at the start"), slow
    cid.close()
