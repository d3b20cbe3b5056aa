"""Lockstep ordering (``protocol.lockstep``): stamped inputs wait two steps, and robots join the roster at
steps that do not depend on when the network delivered their liveliness tokens."""

from __future__ import annotations

from protocol.lockstep import Roster, StepGate
from protocol.messages import Bid, BidKind, Clock, ClockMode, Pose
from protocol.transport import Envelope


def _clock(step: int, robots: list[str], epoch: int = 1) -> Clock:
    return Clock(t=step * 0.1, step=step, dt=0.1, mode=ClockMode.LOCKSTEP, robots=robots, epoch=epoch)


def _bid(robot: str, t: float) -> Envelope:
    bid = Bid(auction_id="s1-0001/r1", round=1, robot=robot, kind=BidKind.BID, value=1.0, t=t,
              pose=Pose(x=0.0, y=0.0), battery_pct=90.0)  # fmt: skip
    return Envelope(key=f"btfleet/f/auction/bid/robot/{robot}/s1", msg=bid, parts=None)


def test_gate_releases_two_steps_after_the_stamp_in_stamp_then_key_order():
    gate = StepGate()
    for robot, t in (("r2", 0.1), ("r1", 0.1), ("r3", 0.0)):
        gate.hold(_bid(robot, t))
    assert gate.release(_clock(1, [])) == []
    assert [e.msg.robot for e in gate.release(_clock(2, []))] == ["r3"]
    assert [e.msg.robot for e in gate.release(_clock(3, []))] == ["r1", "r2"]
    assert len(gate) == 0


def test_gate_counts_a_message_that_came_after_its_step_was_released_but_not_a_repeat():
    gate = StepGate()
    gate.hold(_bid("r1", 0.0))
    assert [e.msg.robot for e in gate.release(_clock(2, []))] == ["r1"]
    gate.hold(_bid("r1", 0.0))  # the same bid again (a re-sent answer): not late
    gate.hold(_bid("r2", 0.0))  # first heard now, two steps after its stamp was released
    gate.hold(_bid("r3", 0.2))  # in time for step 4
    assert gate.late == 1
    assert [e.msg.robot for e in gate.release(_clock(4, []))] == ["r1", "r2", "r3"]


def test_lockstep_joins_come_from_the_last_clock_of_the_step_before():
    roster = Roster()
    roster.liveliness("r9", True)  # liveliness never adds a robot in lockstep
    roster.clock(_clock(0, ["r2"]))
    assert roster.joined(lockstep=True) == []  # nothing settled before step 0
    roster.clock(_clock(0, ["r1", "r2"]))  # r1 registered during step 0: the world repeats the clock
    roster.clock(_clock(1, ["r1", "r2", "r3"]))
    assert roster.joined(lockstep=True) == ["r1", "r2"]  # step 0's last clock, in id order
    assert roster.joined(lockstep=True) == []
    roster.clock(_clock(2, ["r1", "r2", "r3"]))
    assert roster.joined(lockstep=True) == ["r3"]


def test_a_robot_joins_again_only_after_it_left_the_clock():
    roster = Roster()
    for step, robots in enumerate((["r1"], ["r1"], [], [], ["r1"], ["r1"])):
        roster.clock(_clock(step, robots))
        joined = roster.joined(lockstep=True)
        assert joined == (["r1"] if step in (1, 5) else []), (step, joined)


def test_a_restarted_world_counts_steps_anew():
    roster = Roster()
    roster.clock(_clock(40, ["r1"]))
    roster.clock(_clock(41, ["r1"]))
    assert roster.joined(lockstep=True) == ["r1"]
    roster.clock(_clock(0, [], epoch=2))
    roster.clock(_clock(1, ["r1", "r2"], epoch=2))
    roster.clock(_clock(2, ["r1", "r2"], epoch=2))
    assert roster.joined(lockstep=True) == ["r2"]


def test_free_running_joins_follow_liveliness_and_a_lost_robot_can_join_again():
    roster = Roster()
    roster.liveliness("r2", True)
    roster.liveliness("r1", True)
    assert roster.joined(lockstep=False) == ["r1", "r2"]
    assert roster.joined(lockstep=False) == []
    roster.liveliness("r1", False)
    roster.liveliness("r1", True)
    assert roster.joined(lockstep=False) == ["r1"]
