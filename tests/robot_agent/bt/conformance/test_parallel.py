"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_parallel.cpp`` (each test names its gtest)."""

from __future__ import annotations

import pytest

from .helpers import F, Factory, I, R, S, Stats, node, statuses, tick_while_running, timed

LEAVES = ("condition_1", "condition_2", "action_1", "action_2")


def simple(success_count: int = 4, failure_count: int = 1, ms=(100, 300)):
    """SimpleParallelTest's fixture (its thresholds set through the ports)."""
    f = Factory()
    tree = f.fixture(f"""<Parallel success_count="{success_count}" failure_count="{failure_count}">
        <ConditionTest name="condition_1"/><AsyncActionTest name="action_1"/>
        <ConditionTest name="condition_2"/><AsyncActionTest name="action_2"/></Parallel>""")
    node(tree, "action_1").ms, node(tree, "action_2").ms = ms
    return f, tree


def complex_(root=2, left=(3, 1), right=(1, 1)):
    """ComplexParallelTest's fixture."""
    f = Factory()
    tree = f.fixture(f"""<Parallel name="root" success_count="{root}">
        <Parallel name="par1" success_count="{left[0]}" failure_count="{left[1]}">
          <ConditionTest name="condition_1"/><AsyncActionTest name="action_1"/>
          <ConditionTest name="condition_2"/><AsyncActionTest name="action_2"/></Parallel>
        <Parallel name="par2" success_count="{right[0]}" failure_count="{right[1]}">
          <ConditionTest name="condition_3"/><AsyncActionTest name="action_3"/></Parallel></Parallel>""")
    node(tree, "action_1").ms, node(tree, "action_2").ms, node(tree, "action_3").ms = 100, 200, 400
    return f, tree


ALL = ("par1", "condition_1", "condition_2", "action_1", "action_2", "par2", "condition_3", "action_3")


def test_simple_parallel_conditions_true():
    """gtest_parallel.cpp SimpleParallelTest.ConditionsTrue"""
    f, tree = simple()
    assert tree.execute_root() == R and statuses(tree, *LEAVES) == [S, S, R, R]
    f.advance(200)
    assert tree.execute_root() == R and statuses(tree, *LEAVES) == [S, S, S, R]
    f.advance(200)
    assert tree.execute_root() == S and statuses(tree, *LEAVES) == [I, I, I, I]


@pytest.mark.parametrize("threshold", [3, -2])
def test_simple_parallel_threshold_3_and_neg2(threshold):
    """gtest_parallel.cpp SimpleParallelTest.Threshold_3 and SimpleParallelTest.Threshold_neg2"""
    f, tree = simple(threshold, ms=(100, 500))
    assert tree.execute_root() == R and statuses(tree, *LEAVES) == [S, S, R, R]
    f.advance(150)
    assert tree.execute_root() == S and statuses(tree, *LEAVES) == [I, I, I, I]


def test_simple_parallel_threshold_neg1():
    """gtest_parallel.cpp SimpleParallelTest.Threshold_neg1"""
    f, tree = simple(-1, ms=(100, 500))
    assert tree.execute_root() == R and statuses(tree, *LEAVES) == [S, S, R, R]
    f.advance(150)
    assert tree.execute_root() == R and statuses(tree, *LEAVES) == [S, S, S, R]
    f.advance(650)
    assert tree.execute_root() == S and statuses(tree, *LEAVES) == [I, I, I, I]


def test_simple_parallel_threshold_failure_neg1():
    """gtest_parallel.cpp SimpleParallelTest.Threshold_thresholdFneg1"""
    f, tree = simple(1, -1, ms=(100, 200))
    for name in LEAVES:
        node(tree, name).result = F
    assert tree.execute_root() == R
    f.advance(250)
    assert tree.execute_root() == F


def test_simple_parallel_threshold_2():
    """gtest_parallel.cpp SimpleParallelTest.Threshold_2"""
    _, tree = simple(2)
    assert tree.execute_root() == S and statuses(tree, *LEAVES) == [I, I, I, I]


def test_complex_parallel_conditions_true():
    """gtest_parallel.cpp ComplexParallelTest.ConditionsTrue"""
    f, tree = complex_()
    assert tree.execute_root() == R
    assert statuses(tree, *ALL) == [R, S, S, R, R, S, I, I]
    f.advance(200)
    assert tree.execute_root() == S and statuses(tree, *ALL) == [I] * 8


def test_complex_parallel_conditions_left_false():
    """gtest_parallel.cpp ComplexParallelTest.ConditionsLeftFalse"""
    _, tree = complex_(left=(3, 3))
    node(tree, "condition_1").result = node(tree, "condition_2").result = F
    assert tree.execute_root() == F and statuses(tree, *ALL) == [I] * 8


def test_complex_parallel_condition_right_false():
    """gtest_parallel.cpp ComplexParallelTest.ConditionRightFalse"""
    _, tree = complex_()
    node(tree, "condition_3").result = F
    assert tree.execute_root() == F and statuses(tree, *ALL) == [I] * 8


def test_complex_parallel_condition_right_false_threshold_f_2():
    """gtest_parallel.cpp ComplexParallelTest.ConditionRightFalse_thresholdF_2"""
    f, tree = complex_(right=(1, 2))
    node(tree, "condition_3").result = F
    assert tree.execute_root() == R and statuses(tree, *ALL) == [R, S, S, R, R, R, F, R]
    f.advance(500)
    assert tree.execute_root() == S and statuses(tree, *ALL) == [I] * 8


def test_complex_parallel_condition_right_false_action_1_done():
    """gtest_parallel.cpp ComplexParallelTest.ConditionRightFalseAction1Done"""
    f, tree = complex_(left=(4, 1), right=(1, 2))
    node(tree, "condition_3").result = F
    tree.execute_root()
    f.advance(300)
    assert tree.execute_root() == R
    assert statuses(tree, "par1", "condition_1", "condition_2", "action_1", "action_2") == [S, I, I, I, I]
    assert statuses(tree, "par2", "action_3") == [R, R]
    f.advance(300)
    assert tree.execute_root() == S
    assert statuses(tree, "par1", "action_1", "par2", "action_3") == [I, I, I, I]


def test_failing_parallel():
    """gtest_parallel.cpp Parallel.FailingParallel"""
    f = Factory()
    f.registry.register("GoodTest", timed(200, S))
    f.registry.register("BadTest", timed(100, F))
    f.registry.register("SlowTest", timed(300, S))
    tree = f.tree("""<Parallel name="parallel" success_count="1" failure_count="3">
        <GoodTest name="first"/><BadTest name="second"/><SlowTest name="third"/></Parallel>""")
    stats = Stats(tree)
    assert tick_while_running(tree, f) == S
    assert stats.success.get("first") == 1 and stats.failure.get("second") == 1
    assert stats.failure.get("third", 0) == 0


@pytest.mark.parametrize(("max_failures", "expected"), [(1, F), (2, S)])
def test_parallel_all(max_failures, expected):
    """gtest_parallel.cpp Parallel.ParallelAll"""
    f = Factory()
    f.registry.register("GoodTest", timed(300, S))
    f.registry.register("BadTest", timed(100, F))
    tree = f.tree(f"""<ParallelAll max_failures="{max_failures}"><BadTest name="first"/>
        <GoodTest name="second"/><GoodTest name="third"/></ParallelAll>""")
    stats = Stats(tree)
    assert tick_while_running(tree, f) == expected
    assert stats.failure.get("first") == 1
    assert stats.success.get("second") == 1 and stats.success.get("third") == 1


def test_issue_593():
    """gtest_parallel.cpp Parallel.Issue593"""
    f = Factory()
    counters = f.test_tick("Test", 1)
    tree = f.tree("""<Sequence><Script code="test := true"/><Parallel failure_count="1" success_count="-1">
        <TestA _skipIf="test == true"/><Sleep msec="100"/></Parallel></Sequence>""")
    tick_while_running(tree, f)
    assert counters[0] == 0


def test_pause_with_retry():
    """gtest_parallel.cpp Parallel.PauseWithRetry (1 ms of the tree's clock between ticks)"""
    f = Factory()
    tree = f.tree("""<Parallel><Sequence><Sleep msec="150"/><Script code="paused := false"/><Sleep msec="150"/>
        </Sequence><Sequence><Script code="paused := true; done := false"/>
        <RetryUntilSuccessful _while="paused" num_attempts="-1" _onHalted="done = true"><AlwaysFailure/>
        </RetryUntilSuccessful></Sequence></Parallel>""")
    status, done_at = tree.tick_exactly_once(), None
    while status == R:
        f.advance(1)
        if done_at is None and tree.blackboard.get("done") == 1:
            done_at = f.clock() * 1000
        status = tree.tick_exactly_once()
    assert status == S
    assert done_at is not None and abs(done_at - 150) <= 80
    assert abs(f.clock() * 1000 - 300) <= 160


@pytest.mark.parametrize(("control", "second_count"), [("Sequence", 1), ("ReactiveSequence", 2)])
def test_issue_819_sequence_vs_reactive_sequence(control, second_count):
    """gtest_parallel.cpp Parallel.Issue819_SequenceVsReactiveSequence"""
    f = Factory()
    counts = {"cond1": 0, "cond2": 0}

    def condition(node) -> bool:
        counts[node.name] += 1
        return True

    f.registry.condition("TestCondition", condition)
    tree = f.tree(f"""<Parallel success_count="2" failure_count="1">
        <{control}><TestCondition name="cond1"/><Sleep msec="200"/></{control}>
        <{control}><TestCondition name="cond2"/><Sleep msec="200"/></{control}></Parallel>""")
    assert tree.tick_exactly_once() == R and counts == {"cond1": 1, "cond2": 1}
    f.advance(50)
    assert tree.tick_exactly_once() == R and counts == {"cond1": second_count, "cond2": second_count}
