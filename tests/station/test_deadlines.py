"""Tasks that end instead of waiting forever (station/deadlines.py), on the real in-process Auctioneer."""

from __future__ import annotations

import math

import msgspec

from protocol.messages import Bid, BidKind, GoTo, HelpCall, HelpReason, Pose, RobotInfo, TaskState
from station.auctioneer import Auctioneer
from station.deadlines import Capabilities, Deadlines
from station.rounds import AuctionConfig, Round
from tests.station.test_auctioneer import entry


def _bid(robot: str, reason: str, value: float = math.inf) -> Bid:
    kind = BidKind.BID if math.isfinite(value) else BidKind.CANNOT
    return Bid(auction_id="s1-0001/r1", round=1, robot=robot, kind=kind, value=value, pose=Pose(x=0, y=0),
               battery_pct=50, reason=reason)  # fmt: skip


def test_a_rounds_answers_group_the_robots_by_their_reason():
    rnd = Round("s1-0001", 1, 1.0)
    bids = [_bid("r2", "unmet requirements: lift"), _bid("r1", "unmet requirements: lift"), _bid("r3", "battery"),
            _bid("r5", ""), _bid("r4", "", 3.0)]  # fmt: skip
    rnd.bids = {b.robot: b for b in bids}
    assert rnd.answers() == "r1, r2 CANNOT: unmet requirements: lift; r3 CANNOT: battery; r5 CANNOT: no reason given"


def test_capabilities_say_why_nobody_can_and_stay_silent_while_unsure():
    caps = Capabilities()
    assert caps.unmet(["lift"], []) is None, "nobody alive: not counted (the fleet may not be up)"
    assert "no robot is alive yet" in caps.warning(["lift"], [], "s1")
    caps.heard(RobotInfo(robot="r1", capabilities=["gripper"]))
    assert caps.unmet(["lift"], ["r1", "r2"]) is None, "r2 has not said what it can do"
    assert (
        caps.warning(["lift"], ["r1", "r2"], "s1") == "no live robot known to station s1 has lift (r2: not heard yet)"
    )
    caps.heard(RobotInfo(robot="r2", capabilities=["lift"]))
    assert caps.unmet(["lift"], ["r1", "r2"]) is None and caps.warning(["lift"], ["r1", "r2"], "s1") == ""
    assert caps.unmet(["lift", "gripper"], ["r1", "r2"]) == (
        "no live robot has all of gripper, lift (capabilities: r1: gripper; r2: lift)"
    )
    caps.lost("r2")
    assert caps.unmet(["lift", "gripper"], ["r1"]) == "no live robot has lift (capabilities: r1: gripper)"
    assert caps.warning([], ["r1"], "s1") == ""


def _auction(**cfg) -> tuple[Auctioneer, Deadlines]:
    a = Auctioneer("s1", AuctionConfig(**cfg))
    a.clock(0.0)
    return a, Deadlines(a)


def test_stuck_calls_count_per_point_and_progress_starts_the_count_again():
    a, d = _auction(stuck_limit=2)
    e = entry(1, body=[GoTo(x=1, y=1), GoTo(x=5, y=5)])
    a.submitted(e)

    def stuck(robot: str) -> None:
        d.help_call(HelpCall(robot=robot, pose=Pose(x=0, y=0), reason=HelpReason.STUCK, task_id=e.id))

    stuck("r1")
    e.task = msgspec.structs.replace(e.task, body=[GoTo(x=1, y=1, done=True), GoTo(x=5, y=5)])  # on to the goal
    stuck("r2")
    assert e.state != TaskState.FAILED, "one call at (1, 1), one at (5, 5)"
    d.help_call(HelpCall(robot="r3", pose=Pose(x=0, y=0), reason=HelpReason.BATTERY, task_id=e.id))
    assert e.state != TaskState.FAILED, "only stuck calls count"
    d.help_call(HelpCall(robot="r3", pose=Pose(x=0, y=0), reason=HelpReason.STUCK, task_id="s2-0001"))
    assert e.state != TaskState.FAILED, "another station's task counts there"
    stuck("r3")
    assert e.state == TaskState.FAILED and e.reason.startswith("2 stuck help calls on the way to (5, 5) (r2, r3)")
    assert not d.stuck, "a failed task's counts are dropped"


def test_the_unmet_deadline_counts_only_while_every_live_robot_said_it_cannot():
    a, d = _auction(unmet_deadline_s=10.0)
    e = entry(1)
    e.task = msgspec.structs.replace(e.task, header=msgspec.structs.replace(e.task.header, requirements=["lift"]))
    a.submitted(e)
    for t in range(0, 30, 2):  # nobody alive for 30 s: the fleet may not be up yet
        a.clock(float(t))
        d.tick(float(t))
    assert e.state == TaskState.QUEUED
    a.robot_alive("r1")
    d.capabilities.heard(RobotInfo(robot="r1", capabilities=["gripper"]))
    for t in range(30, 39, 2):
        a.clock(float(t))
        d.tick(float(t))
    assert e.state != TaskState.FAILED, "8 s of 10"
    a.clock(40.0)
    d.tick(40.0)
    assert e.state == TaskState.FAILED
    assert e.reason == "no live robot has lift (capabilities: r1: gripper) for 10 s (--unmet-deadline 10)"
