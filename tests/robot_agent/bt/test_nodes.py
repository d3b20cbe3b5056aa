"""Truth tables for every node against the seed's Algorithms 1-8, plus halting across ticks."""

from __future__ import annotations

import itertools

import pytest

from robot_agent.bt import (
    FAILURE,
    IDLE,
    RUNNING,
    SKIPPED,
    SUCCESS,
    Fallback,
    Flipper,
    ForceFailure,
    ForceSuccess,
    FunctionAction,
    FunctionCondition,
    Inverter,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    Repeat,
    RetryUntilSuccessful,
    Sequence,
    SequenceWithMemory,
    TickError,
    Tree,
)
from tests.robot_agent.bt.probes import Probe, probes

S, F, R = SUCCESS, FAILURE, RUNNING
TRIPLES = list(itertools.product((S, F, R), repeat=3))


# ---- the seed's algorithms, written out as reference -----------------------------------------------------
def seed_selector(results):
    """Algorithm 1: tick left to right; return at the first success or running; fail if all fail."""
    for i, r in enumerate(results):
        if r != F:
            return r, i + 1
    return F, len(results)


def seed_sequence(results):
    """Algorithm 2: tick left to right; return at the first failure or running; succeed if all succeed."""
    for i, r in enumerate(results):
        if r != S:
            return r, i + 1
    return S, len(results)


def seed_parallel(results):
    """Algorithm 3 (sequence policy): fail at once on a failure; succeed when all succeed; else run."""
    for i, r in enumerate(results):
        if r == F:
            return F, i + 1
    return (S if all(r == S for r in results) else R), len(results)


def one_tick(composite, results):
    kids = probes(*results)
    tree = Tree(composite.add(*kids))
    status = tree.tick()
    ticked = sum(k.ticks for k in kids)
    return status, ticked, kids, tree


@pytest.mark.parametrize("results", TRIPLES)
@pytest.mark.parametrize("cls", [Sequence, ReactiveSequence, SequenceWithMemory])
def test_sequence_truth_table(cls, results):
    status, ticked, kids, tree = one_tick(cls("seq"), results)
    assert (status, ticked) == seed_sequence(results)
    snap = tree.snapshot()
    assert [snap.get(k.id) for k in kids][:ticked] == list(results[:ticked])
    assert all(k.id not in snap for k in kids[ticked:])


@pytest.mark.parametrize("results", TRIPLES)
@pytest.mark.parametrize("cls", [Fallback, ReactiveFallback])
def test_selector_truth_table(cls, results):
    status, ticked, _, _ = one_tick(cls("sel"), results)
    assert (status, ticked) == seed_selector(results)


@pytest.mark.parametrize("results", TRIPLES)
def test_parallel_truth_table(results):
    status, ticked, kids, _ = one_tick(Parallel("par"), results)
    assert (status, ticked) == seed_parallel(results)
    if status == F:  # the children still running were stopped
        assert all(k.halts == 1 for k in kids[:ticked] if k.result == R)


@pytest.mark.parametrize(
    ("cls", "table"),
    [
        (Inverter, {S: F, F: S, R: R}),  # Algorithm 4
        (ForceSuccess, {S: S, F: S, R: R}),  # Algorithm 5 (the seed's Success)
        (ForceFailure, {S: F, F: F, R: R}),  # Algorithm 6 (the seed's Failure)
    ],
)
def test_decorator_truth_tables(cls, table):
    for child, expected in table.items():
        tree = Tree(cls("d").add(Probe("c", child)))
        assert tree.tick() == expected
        assert tree.snapshot()[1] == child


def test_condition_algorithm_7():
    assert Tree(FunctionCondition(lambda: True)).tick() == S
    assert Tree(FunctionCondition(lambda: False)).tick() == F
    assert Tree(FunctionCondition(lambda: S)).tick() == S
    with pytest.raises(TickError, match=r"Condition.*RUNNING"):
        Tree(FunctionCondition(lambda: RUNNING)).tick()


def test_flipper_algorithm_8_alternates_starting_with_success():
    tree = Tree(Flipper())
    assert [tree.tick() for _ in range(5)] == [S, F, S, F, S]


def test_action_function_statuses_and_bad_returns():
    for status in (S, F, R):
        assert Tree(Sequence().add(FunctionAction(lambda s=status: s))).tick() == status
    with pytest.raises(TickError, match="returned None"):
        Tree(Sequence().add(FunctionAction(lambda: None))).tick()
    with pytest.raises(TickError, match="returned True"):
        Tree(Fallback().add(FunctionAction(lambda: True))).tick()
    with pytest.raises(TickError, match="IDLE"):
        Tree(Sequence().add(FunctionAction(lambda: IDLE))).tick()


# ---- memory, reactivity and halting across ticks ---------------------------------------------------------
@pytest.mark.parametrize(
    ("cls", "first", "ticks"),
    [
        (Sequence, S, (1, 2)),  # BehaviorTree.CPP: the running child is resumed
        (ReactiveSequence, S, (2, 2)),  # the seed: every tick starts from the first child
        (Fallback, F, (1, 2)),
    ],
)
def test_running_child_is_resumed_and_reactive_restarts(cls, first, ticks):
    a, b = probes(first, R)
    tree = Tree(cls().add(a, b))
    tree.tick()
    tree.tick()
    assert (a.ticks, b.ticks) == ticks


def tick_then(tree: Tree, probe: Probe, result: int) -> tuple[int, int]:
    """The tree's status at a tick, and at the next one after ``probe`` turned to ``result``."""
    first = tree.tick()
    probe.result = result
    return first, tree.tick()


@pytest.mark.parametrize(("cls", "first", "then"), [(ReactiveSequence, S, F), (ReactiveFallback, F, S)])
def test_reactive_control_halts_its_running_child_when_an_earlier_one_decides(cls, first, then):
    """A ReactiveSequence's earlier child fails, a ReactiveFallback's succeeds: the running one is halted."""
    a, b = probes(first, R)
    tree = Tree(cls().add(a, b))
    assert tick_then(tree, a, then) == (R, then)
    assert b.halts == 1 and not b.running
    assert tree.snapshot().get(b.id) is None


def test_sequence_with_memory_does_not_redo_finished_children():
    a, b = probes(S, F)
    tree = Tree(SequenceWithMemory().add(a, b))
    assert tick_then(tree, b, S) == (F, S)
    assert (a.ticks, b.ticks) == (1, 2)


def test_tree_halt_halts_running_nodes_and_clears_status():
    a, b = probes(S, R)
    seq = Sequence().add(a, Inverter().add(b))
    tree = Tree(seq)
    assert tree.tick() == R and b.running
    tree.halt()
    assert b.halts == 1 and not b.running and tree.status == IDLE
    assert tree.tick() == R and b.starts == 2  # started afresh


def test_parallel_counts():
    a, b, c = probes(R, S, R)
    tree = Tree(Parallel(success_count=1).add(a, b, c))
    assert tree.tick() == S and a.halts == 1 and c.ticks == 0  # decided at once, the runner halted
    a, b, c = probes(F, R, R)
    assert Tree(Parallel().add(a, b, c)).tick() == F and b.ticks == 0  # the seed's policy: fail at once
    a, b, c = probes(F, R, S)
    tree = Tree(Parallel(success_count=2, failure_count=2).add(a, b, c))
    assert tree.tick() == R
    b.result = F
    assert tree.tick() == F
    assert c.ticks == 1  # a finished child is not ticked again


def test_parallel_allows_several_running_children_and_finishes_when_all_succeed():
    a, b = probes(R, R)
    tree = Tree(Parallel().add(a, b))
    assert tree.tick() == R and a.running and b.running
    a.result = S
    assert tree.tick() == R
    b.result = S
    assert tree.tick() == S and a.ticks == 2 and b.ticks == 3


def test_repeat_and_retry():
    p = Probe("c", S)
    assert Tree(Repeat(count=3).add(p)).tick() == S and p.ticks == 3
    p = Probe("c", F)
    assert Tree(Repeat(count=3).add(p)).tick() == F and p.ticks == 1
    # -1 with a synchronous child: RUNNING after each cycle, with a wake-up; BehaviorTree.CPP's tickOnce
    # would spin for ever, ours stops after max_wakeups re-ticks
    p = Probe("c", S)
    tree = Tree(Repeat(count=-1).add(p), max_wakeups=10)
    assert [tree.tick_exactly_once() for _ in range(3)] == [R, R, R] and p.ticks == 3
    assert tree.tick() == R and p.ticks == 3 + 11 and tree.wakeup_limit_hits == 1
    results = iter([F, F, S])
    tree = Tree(RetryUntilSuccessful(count=5).add(FunctionAction(lambda: next(results))))
    assert tree.tick() == S
    p = Probe("c", F)
    assert Tree(RetryUntilSuccessful(count=2).add(p)).tick() == F and p.ticks == 2


def test_status_numbers_match_the_protocol():
    from protocol.messages.bt import NodeStatus

    assert tuple(int(s) for s in NodeStatus) == (IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED)
