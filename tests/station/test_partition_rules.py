"""The station's side of the partition rules (protocol/lease.py): a holder's task is re-auctioned only
once the holder has been silent for the lease plus the margin (a lost liveliness token waits as long),
and a report or acceptance of an older round than the task's latest can neither take nor complete it.

These drive the real ``Auctioneer`` through its events, in simulated time.
"""

from __future__ import annotations

from protocol.lease import LEASE_S, REAUCTION_MARGIN_S
from protocol.messages import RobotInfo, TaskProgress, TaskState
from station.rounds import Announce, Changed, Publish
from tests.station.test_auctioneer import ack, auctioneer, bid, entry, of

WAIT = LEASE_S + REAUCTION_MARGIN_S


def held_by_r1(t0: float = 0.0):
    """One task, won and accepted by r1 in round 1 at ``t0``."""
    a = auctioneer(("r1", "r2"), t=t0)
    a.submitted(entry(1))
    a.bid(bid("s1-0001", 1, "r1", 1.0, t=t0))
    a.bid(bid("s1-0001", 1, "r2", 2.0, t=t0))
    a.ack(ack("s1-0001", 1, "r1"))
    assert a.tasks["s1-0001"].state == TaskState.ASSIGNED and a.tasks["s1-0001"].robot == "r1"
    a.take()
    return a


def test_a_silent_holder_keeps_its_task_for_the_lease_and_margin_then_it_is_reauctioned():
    a = held_by_r1()
    for t in range(1, int(WAIT)):  # r2 keeps talking, r1 says nothing (cut off)
        a.robot_info(RobotInfo(robot="r2", t=float(t)))
        a.clock(float(t))
        assert a.tasks["s1-0001"].robot == "r1" and not of(a.take(), Announce), f"re-auctioned at t={t}"
    a.clock(WAIT + 0.1)
    e = a.tasks["s1-0001"]
    assert e.state == TaskState.AUCTIONING and e.round == 2, (e.state, e.reason)
    effects = a.take()
    assert of(effects, Announce)[0].msg.round == 2
    (requeued,) = [c.reason for c in of(effects, Changed) if c.status.state == TaskState.QUEUED]
    assert "r1" not in requeued or "not heard since t=0" in requeued, requeued


def test_a_holder_that_talks_keeps_its_task():
    a = held_by_r1()
    for t in range(1, 40):
        if t % 2 == 0:
            a.robot_info(RobotInfo(robot="r1", committed_task="s1-0001", t=float(t)))
        a.clock(float(t))
    assert a.tasks["s1-0001"].robot == "r1" and a.tasks["s1-0001"].state == TaskState.ASSIGNED


def test_lost_liveliness_waits_for_the_lease_and_margin_since_the_holder_was_last_heard():
    a = held_by_r1()
    a.robot_info(RobotInfo(robot="r1", committed_task="s1-0001", t=3.0))
    a.clock(4.0)
    a.robot_lost("r1")  # the token went (a partition, or a crash): the robot may still be driving
    assert a.tasks["s1-0001"].robot == "r1", "re-auctioned before the robot's own lease ran out"
    a.clock(3.0 + WAIT - 0.5)
    assert a.tasks["s1-0001"].robot == "r1"
    a.clock(3.0 + WAIT + 0.1)
    e = a.tasks["s1-0001"]
    assert e.state == TaskState.AUCTIONING and e.round == 2, e.reason
    (requeued,) = [c.reason for c in of(a.take(), Changed) if c.status.state == TaskState.QUEUED]
    assert "robot r1 liveliness lost, not heard since t=3" in requeued, requeued


def test_late_accept_of_an_older_round_never_takes_the_task():
    a = held_by_r1()
    a.robot_lost("r1")
    a.clock(WAIT + 1)  # re-auctioned: round 2 collecting
    assert a.tasks["s1-0001"].round == 2
    a.take()
    a.robot_alive("r3")
    a.ack(ack("s1-0001", 1, "r3"))  # r3's acceptance of round 1, delivered late across the partition
    e = a.tasks["s1-0001"]
    assert e.robot != "r3" and e.state == TaskState.AUCTIONING, (e.state, e.robot, e.reason)
    assert of(a.take(), Publish), "the late robot is told the authoritative status"


def test_late_done_report_of_an_older_round_cannot_complete_a_reauctioned_task():
    a = held_by_r1()
    a.robot_lost("r1")
    a.clock(WAIT + 1)  # round 2 announced
    a.robot_alive("r1")  # the partition healed; r1's completion from round 1 arrives
    a.progress(TaskProgress(task_id="s1-0001", robot="r1", round=1, state=TaskState.COMPLETED, t=WAIT + 1.5))
    e = a.tasks["s1-0001"]
    assert e.state != TaskState.COMPLETED, "a report from before the re-auction completed the task"
    assert of(a.take(), Publish)


def test_late_done_report_of_the_holder_from_an_older_round_is_stale():
    a = held_by_r1()
    a.robot_lost("r1")
    a.clock(WAIT + 1)
    a.robot_alive("r1")
    a.bid(bid("s1-0001", 2, "r1", 1.0, t=WAIT + 1))
    a.clock(WAIT + 4)
    a.ack(ack("s1-0001", 2, "r1"))
    assert a.tasks["s1-0001"].robot == "r1" and a.tasks["s1-0001"].round == 2
    a.progress(TaskProgress(task_id="s1-0001", robot="r1", round=1, state=TaskState.COMPLETED, t=WAIT + 4))
    assert a.tasks["s1-0001"].state == TaskState.ASSIGNED, "round 1's late completion counted in round 2"
    a.progress(TaskProgress(task_id="s1-0001", robot="r1", round=2, state=TaskState.COMPLETED, t=WAIT + 5))
    assert a.tasks["s1-0001"].state == TaskState.COMPLETED


def test_a_robot_heard_again_after_its_silence_hears_the_queue_without_back_off():
    a = held_by_r1()
    a.robot_lost("r2")  # r2 is gone: nobody can take r1's task when it is re-auctioned
    a.clock(WAIT + 0.1)
    a.clock(WAIT + 3.0)  # round 2 had no bidder: backed off
    e = a.tasks["s1-0001"]
    assert e.state == TaskState.QUEUED and e.not_before > WAIT + 3.0, (e.state, e.not_before)
    a.take()
    a.robot_info(RobotInfo(robot="r1", t=WAIT + 3.0))  # the partition healed
    a.clock(WAIT + 3.2)
    assert [x.msg.round for x in of(a.take(), Announce)] == [3], "announced at once, not after the back-off"
