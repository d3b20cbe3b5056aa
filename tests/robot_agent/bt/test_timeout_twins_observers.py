"""Timeout on a fake simulated clock, twin nodes, observers and the tick interval."""

from __future__ import annotations

from robot_agent.bt import (
    FAILURE,
    IDLE,
    RUNNING,
    SUCCESS,
    ManualClock,
    ReactiveFallback,
    ReactiveSequence,
    Sequence,
    Timeout,
    Tree,
    TwinGroup,
    TwinLeaf,
)
from robot_agent.bt.observers import ChangeRecorder, Coverage, bt_status_message, bt_tree_message
from tests.robot_agent.bt.probes import Probe


def test_timeout_uses_the_simulated_clock_only():
    clock = ManualClock()
    p = Probe("slow", RUNNING)
    tree = Tree(Timeout(msec=500).add(p), clock=clock)
    assert tree.tick() == RUNNING
    clock.advance(0.4)
    assert tree.tick() == RUNNING
    clock.advance(0.1)
    assert tree.tick() == FAILURE
    assert p.halts == 1 and not p.running and p.ticks == 2
    assert tree.snapshot() == {0: FAILURE}  # the child was not ticked on the expiring tick
    assert tree.tick() == RUNNING and p.starts == 2  # a fresh timer


def test_timeout_passes_a_finished_child_and_resets():
    clock = ManualClock()
    p = Probe("c", RUNNING)
    tree = Tree(Timeout(msec=1000).add(p), clock=clock)
    tree.tick()
    clock.advance(0.9)
    p.result = SUCCESS
    assert tree.tick() == SUCCESS
    clock.advance(5)
    p.result = RUNNING
    assert tree.tick() == RUNNING  # the timer restarted with the new run


def test_twins_share_one_status_and_one_state():
    impl = Probe("CallHelp", RUNNING)
    group = TwinGroup("help", impl)
    first, second = TwinLeaf(group), TwinLeaf(group)
    gate = Probe("gate", FAILURE)
    tree = Tree(Sequence().add(ReactiveFallback().add(gate, first), second))
    assert tree.tick() == RUNNING
    snap = tree.snapshot()
    assert snap[first.id] == snap[second.id] == RUNNING  # the un-reached twin shows the same status
    assert second.id not in tree.reached()
    impl.result = SUCCESS
    assert tree.tick() == SUCCESS
    # one implementation for both positions: the first twin finished the run, the second starts a new one
    assert impl.starts == 2 and impl.ticks == 3
    assert tree.snapshot()[first.id] == tree.snapshot()[second.id] == SUCCESS


def test_observer_gets_changes_per_tick_and_costs_nothing_without_one():
    a, b = Probe("a", SUCCESS), Probe("b", RUNNING)
    tree = Tree(ReactiveSequence("root").add(a, b))
    tree.tick()
    assert tree._previous == {} and tree.last_snapshot == {}  # nobody asked: no snapshot was built
    rec = tree.add_observer(ChangeRecorder())
    cov = tree.add_observer(Coverage())
    tree.tick()
    assert rec.ticks[-1] == (2, RUNNING, [(0, RUNNING), (1, SUCCESS), (2, RUNNING)])
    tree.tick()
    assert rec.ticks[-1][2] == []  # nothing changed
    a.result = FAILURE
    tree.tick()
    assert rec.ticks[-1][2] == [(0, FAILURE), (1, FAILURE), (2, IDLE)]  # b was halted, not reached
    assert b.halts == 1
    a.result = SUCCESS
    b.result = SUCCESS
    tree.tick()
    assert cov.counts[2][RUNNING] == 2 and cov.never_reached(tree) == []
    tree.halt()
    assert rec.ticks[-1][1] == IDLE and rec.ticks[-1][2] == [(0, IDLE), (1, IDLE), (2, IDLE)]


def test_protocol_messages_for_the_live_monitor():
    from protocol.codec import decode, encode

    tree = Tree(Sequence("root").add(Probe("a", SUCCESS), Probe("b", RUNNING)), clock=ManualClock(12.5))
    seen = []
    tree.add_observer(lambda t, changes: seen.append(bt_status_message("r1", t, changes)))
    tree.tick()
    from protocol.messages.bt import BtStatus

    msg = decode(encode(seen[0]), BtStatus)
    assert msg.tick == 1 and msg.t == 12.5 and int(msg.root) == RUNNING
    assert [(i, int(s)) for i, s in msg.changes] == [(0, RUNNING), (1, SUCCESS), (2, RUNNING)]
    nodes = bt_tree_message("r1", tree).nodes
    assert [(n.id, n.parent, n.name) for n in nodes] == [(0, -1, "root"), (1, 0, "a"), (2, 0, "b")]


def test_tick_if_due_follows_the_interval_of_the_clock():
    clock = ManualClock()
    p = Probe("a", SUCCESS)
    tree = Tree(Sequence().add(p), clock=clock, interval=0.5)
    ticks = 0
    for _ in range(20):
        if tree.tick_if_due() is not None:
            ticks += 1
        clock.advance(0.1)
    assert ticks == 4 and p.ticks == 4
