"""Lockstep ordering (``protocol.lockstep``): stamped inputs wait two steps, and robots join the roster at
steps that do not depend on when the network delivered their liveliness tokens."""

from __future__ import annotations

from protocol import keys
from protocol.lockstep import KEEPALIVE_S, Participant, Roster, StepGate
from protocol.messages import Bid, BidKind, Clock, ClockMode, Pose, StepDone
from protocol.transport import Envelope
from tests.conftest import wait_for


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


class _Wall:
    """A wall clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _step_dones(node) -> list[int]:
    out = []
    for e in node.inbox.drain():
        if isinstance(e, Envelope) and isinstance(e.msg, StepDone):
            assert (e.msg.participant, e.msg.role, e.parts.speaker) == ("r1", "robot", "r1")
            out.append(e.msg.step)
    return out


def test_participant_reports_confirms_and_keeps_alive_over_a_real_router(make_node):
    world, robot = make_node("world", "main"), make_node("robot", "r1")
    world.subscribe(world.keys.any_speaker(keys.STEP_DONE))
    wall = _Wall()
    p = Participant(robot, "r1", "robot", wall=wall)
    assert p.fresh(0) and not p.keep_alive()  # nothing finished yet: nothing to keep alive
    wait_for(lambda: (p.confirm(0), _step_dones(world))[1], what="the router to carry StepDone")
    p.done(0, lockstep=False)  # free-running: recorded, not reported, and no Keep-alives
    wall.now += 10
    assert not p.fresh(0) and p.fresh(1) and not p.keep_alive()
    p.done(1)
    assert not p.keep_alive()  # just reported
    wall.now += KEEPALIVE_S - 0.01
    assert not p.keep_alive()
    wall.now += 0.02
    assert p.keep_alive() and not p.keep_alive()  # one per KEEPALIVE_S
    p.confirm(1)  # the world re-sent step 1's clock
    p.done(2)
    got: list[int] = []
    wait_for(lambda: got.extend(_step_dones(world)) or got[-1:] == [2], what="step 2's StepDone")
    # done, Keep-alive, confirmation, done; nothing for the free-running step (late copies of the warm-up aside)
    assert [s for s in got if s != 0] == [1, 1, 1, 2] and p.done_step == 2
