"""Help calls, live tree status, the tree queryable and malformed input, with real processes."""

from __future__ import annotations

import itertools
import math

import pytest

from protocol import keys
from protocol.messages import BidKind, BtTree, BtTreeRequest, HelpReason, NodeStatus, TaskState
from robot_agent import trees
from robot_agent.bt.builder import load_tree, stub_leaves

pytestmark = pytest.mark.e2e


def test_a_robot_that_cannot_move_calls_for_help_and_stays_silent(start_world, start_robot, station):
    start_world()
    s = station()
    start_robot("r1", "--spawn", "6,2,0", "--battery-pct", "0")
    s.wait(lambda: sum(c.reason == HelpReason.IMMOBILE for c in s.heard.helps) >= 3, 30, "three help calls")
    calls = list(s.heard.helps)
    # Before the world marks the empty battery immobile, the CID already says it cannot return.
    assert {c.reason for c in calls} <= {HelpReason.IMMOBILE, HelpReason.CANNOT_RETURN}
    assert calls[-1].reason == HelpReason.IMMOBILE and "battery" in calls[-1].text
    seqs = [c.seq for c in calls]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), seqs
    immobile = [c.t for c in calls if c.reason == HelpReason.IMMOBILE]
    assert all(b - a == pytest.approx(1.0, abs=0.11) for a, b in itertools.pairwise(immobile))
    assert math.dist((calls[0].pose.x, calls[0].pose.y), (6.0, 2.0)) < 0.1
    # While it calls for help it does not bid (a station would take a bid as "working again").
    task = s.task((4.0, 4.0), (8.0, 4.0))
    auction = s.announce(task)
    s.wait(lambda: len(s.heard.helps) >= len(calls) + 3, 30, "more help calls")
    assert s.bid_of(auction, "r1") is None


def test_tree_status_queryable_and_malformed_messages(start_world, start_robot, station, make_node):
    start_world()
    s = station()
    proc = start_robot("r1", "--spawn", "4,4,0")
    # The tree with node ids, as the shipped file builds it.
    client = make_node("client", "mon")
    answers = []
    s.wait(lambda: answers.extend(client.query(keys.BT_TREE, "r1", BtTreeRequest(), timeout=2.0)) or answers, 20,
           "the tree queryable")  # fmt: skip
    served = answers[0]
    assert isinstance(served, BtTree) and served.robot == "r1" and "<BehaviorTree" in served.xml
    local = load_tree(trees.path("robot"), leaf_factory=stub_leaves)
    assert [(n.id, n.parent, n.type, n.name) for n in served.nodes] == [tuple(row) for row in local.node_table()]
    # Per-tick changes, compact: the first tick reaches NegotiateTask (not committed, returning home).
    s.wait(lambda: s.heard.bt, 20, "BT status")
    first = s.heard.bt[0]
    names = {n.id: n.name for n in served.nodes}
    changed = {names[i]: st for i, st in first.changes}
    assert changed["Perception"] == NodeStatus.SUCCESS and changed["NegotiateTask"] == NodeStatus.SUCCESS
    assert all(len(m.changes) < len(served.nodes) for m in s.heard.bt[1:]), "later ticks send only changes"
    # Garbage on the robot's award and announcement keys: dropped, counted, the robot still bids.
    raw = s.node.session
    raw.put(s.node.keys.key(keys.AWARD, "s1", "r1", role="station"), b"\x93not msgpack")
    raw.put(s.node.keys.key(keys.ANNOUNCE, "s1", role="station"), b"\xc1")
    task = s.task((4.0, 4.0), (8.0, 4.0))
    auction = s.announce(task)
    bid = s.wait_bid(auction, "r1")
    assert bid.kind == BidKind.BID
    proc.terminate()
    proc.wait(10)
    err = proc.stderr.read()
    assert err.count("dropped a message") >= 2, err[-2000:]


def test_a_robot_disowns_a_task_its_owner_says_it_holds(start_world, start_robot, station):
    """The owner took a late acknowledgement as acceptance of a task the robot had dropped: the robot says
    it does not hold it (FAILED, once per round), so the owner auctions it again. One it holds, it keeps."""
    start_world()
    s = station()
    start_robot("r1", "--spawn", "4,4,0")
    held = s.task((5.0, 4.0), (9.0, 4.0))
    assert s.award(held, "r1").accept
    for round_ in (3, 3, 4):
        s._status("s1-0777", TaskState.ASSIGNED, "r1", round_)
        s._status(held.header.id, TaskState.ASSIGNED, "r1", 1)
        for _ in range(5):
            s.poll(0.1)

    def failed(task_id):
        return [p for p in s.heard.progress if p.task_id == task_id and p.state == TaskState.FAILED]

    s.wait(lambda: len(failed("s1-0777")) >= 2, 20, "the disowning reports")
    for _ in range(10):
        s.poll(0.1)
    reports = failed("s1-0777")
    assert [(p.robot, p.round) for p in reports] == [("r1", 3), ("r1", 4)]
    assert "does not hold it" in reports[0].reason
    assert failed(held.header.id) == []
