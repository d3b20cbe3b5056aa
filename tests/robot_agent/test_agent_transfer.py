"""A robot whose battery cannot finish its task transfers the rest to another robot, which completes it."""

from __future__ import annotations

import pytest

from protocol.messages import Drop, GoTo, Handover, NodeStatus, Pick, TaskState
from robot_agent import trees
from robot_agent.bt.builder import load_tree, stub_leaves

pytestmark = pytest.mark.e2e


def test_low_battery_robot_transfers_its_task_with_the_payload(start_world, start_robot, station):
    # Hold step 0 until both robots and the station joined: r1 must not charge while r2 starts.
    start_world("--expect", "3")
    s = station()
    # r1's battery is small and low: its CID (trained on 5 %/min) thinks the task fits, the battery drains
    # about four times faster, so CanContinue fails on the way. r2 waits at the far station, able to take
    # a payload from another robot.
    start_robot("r1", "--spawn", "4,4,0", "--battery-wh", "1.0", "--battery-pct", "8")
    start_robot("r2", "--spawn", "21.5,4.6,3.14", "--capabilities", "handover")
    body = [GoTo(x=4.0, y=4.0), Pick(duration_s=1.0), GoTo(x=20.0, y=4.0), Drop(duration_s=1.0)]
    task = s.task((4.0, 4.0), (20.0, 4.0), body=body)
    auction = s.announce(task)
    s.wait_bid(auction, "r1")
    s.wait_bid(auction, "r2")
    assert s.award(task, "r1").accept
    tid = task.header.id
    # r1 becomes the auctioneer of round 2 of the same task, starting where it is, with a handover.
    speaker, ann = s.wait(lambda: next((a for a in s.heard.announces if a[1].task.id == tid), None), 90,
                          "r1's transfer announcement")  # fmt: skip
    assert speaker == "r1" and ann.round == 2 and ann.auction_id == f"{tid}/r2"
    assert ann.task.auctioneer == "r1" and "handover" in ann.task.requirements
    assert ann.task.start.x > 4.5, "the start moved to where r1 is"
    transferring = s.wait(lambda: next((p for p in s.heard.progress if p.state == TaskState.TRANSFERRING), None), 10,
                          "r1's transferring report")  # fmt: skip
    assert transferring.robot == "r1" and transferring.body[0].done and transferring.body[1].done
    done = s.wait_completed(tid, 120)
    assert done.robot == "r2" and done.round == 2
    kinds = [type(b) for b in done.body]
    assert kinds == [GoTo, Pick, Handover, GoTo, Drop] and all(b.done for b in done.body)
    handover = done.body[2]
    assert handover.from_robot == "r1" and abs(handover.x - ann.task.start.x) < 1e-6
    # r1 was freed by the handover: its latest RobotInfo holds no task.
    s.wait(lambda: [i for i in s.heard.infos if i.robot == "r1"][-1].committed_task is None, 10, "r1 free")
    # Out of battery by the handover (Perception fails, CallHelp runs): Task selection is not ticked then.


def test_a_robot_that_hands_its_task_over_ends_that_tick_in_commitment_changed(start_world, start_robot, station):
    """Figure 24's third branch: no payload, so the handover is done while r1 can still move; in that tick
    Task selection fails "Get a task" (the task counts as held until the tick ends) and ExecuteTask (no task
    left), and succeeds in CommitmentChanged."""
    start_world("--expect", "3")
    s = station()
    start_robot("r1", "--spawn", "4,4,0", "--battery-wh", "1.0", "--battery-pct", "8")
    start_robot("r2", "--spawn", "21.5,4.6,3.14")
    task = s.task((4.0, 4.0), (20.0, 4.0), body=[GoTo(x=4.0, y=4.0), GoTo(x=20.0, y=4.0)])
    auction = s.announce(task)
    s.wait_bid(auction, "r1")
    s.wait_bid(auction, "r2")
    assert s.award(task, "r1").accept
    done = s.wait_completed(task.header.id, 120)
    assert done.robot == "r2" and done.round == 2
    ids = {name: i for i, _parent, _type, name in load_tree(trees.path("robot"), leaf_factory=stub_leaves).node_table()}
    succeeded = (ids["CommitmentChanged"], NodeStatus.SUCCESS)
    changed = s.wait(lambda: [m for m in s.heard.bt if m.robot == "r1" and succeeded in m.changes], 10,
                     "CommitmentChanged")  # fmt: skip
    assert len(changed) == 1
    tick = dict(changed[0].changes)
    assert tick[ids["IsNotCommitted"]] == NodeStatus.FAILURE and tick[ids["ExecuteTask"]] == NodeStatus.FAILURE
    assert ids["NegotiateTask"] not in tick, "no negotiation in the tick of the handover"
