"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_decorator.cpp`` (each test names its gtest)."""

from __future__ import annotations

import pytest

from .helpers import F, Factory, I, R, S, node, tick_while_running


@pytest.mark.parametrize(
    ("gtest", "ms", "advance", "expected"),
    [("DeadlineTriggeredTest", 150, 170, F), ("DeadlineNotTriggeredTest", 30, 50, S)],
)
def test_deadline(gtest, ms, advance, expected):
    """gtest_decorator.cpp DeadlineTest.<gtest> (Timeout 100 ms, action 150 ms or 30 ms)"""
    f = Factory()
    tree = f.fixture('<Timeout msec="100"><AsyncActionTest name="action"/></Timeout>')
    node(tree, "action").ms = ms
    assert tree.execute_root() == R and node(tree, "action").status == R
    f.advance(advance)
    assert tree.execute_root() == expected and node(tree, "action").status == I


@pytest.mark.parametrize(
    ("gtest", "decorator", "failure_ticks", "success_ticks"),
    [
        ("RetryTest.RetryTestA", 'RetryUntilSuccessful num_attempts="3"', 3, 1),
        ("RepeatTest.RepeatTestA", 'Repeat num_cycles="3"', 1, 3),
    ],
)
def test_retry_and_repeat(gtest, decorator, failure_ticks, success_ticks):
    """gtest_decorator.cpp <gtest>"""
    tag = decorator.split()[0]
    tree = Factory().fixture(f'<{decorator}><SyncActionTest name="action"/></{tag}>')
    action = node(tree, "action")
    action.result = F
    assert tree.execute_root() == F and action.tick_count == failure_ticks
    action.result, action.tick_count = S, 0
    assert tree.execute_root() == S and action.tick_count == success_ticks


def test_repeat_async():
    """gtest_decorator.cpp RepeatTestAsync.RepeatTestAsync"""
    f = Factory()
    tree = f.fixture('<Repeat num_cycles="3"><AsyncActionTest name="action"/></Repeat>')
    action = node(tree, "action")
    action.ms = 20

    def run() -> int:
        res = tree.execute_root()
        while res == R:
            f.advance(20)
            res = tree.execute_root()
        return res

    assert run() == S and (action.success_count, action.failure_count) == (3, 0)
    action.result = F
    action.success_count = action.failure_count = 0
    assert run() == F and (action.success_count, action.failure_count) == (0, 1)


def test_timeout_and_retry_issue_57():
    """gtest_decorator.cpp TimeoutAndRetry.Issue57 (2 s of the tree's clock, 0.5 ms a tick)"""
    f = Factory()
    tree = f.fixture("""<Timeout msec="9"><RetryUntilSuccessful num_attempts="1000">
        <SyncActionTest name="action"/></RetryUntilSuccessful></Timeout>""")
    node(tree, "action").result = F
    for _ in range(4000):
        assert tree.execute_root() != I
        f.advance(0.5)


def test_run_once():
    """gtest_decorator.cpp Decorator.RunOnce"""
    f = Factory()
    counters = f.test_tick("Test", 2)
    tree = f.tree("<Sequence><RunOnce><TestA/></RunOnce><TestB/></Sequence>")
    for _ in range(5):
        assert tick_while_running(tree, f) == S
    assert counters == [1, 5]


def test_delay_with_xml():
    """gtest_decorator.cpp Decorator.DelayWithXML"""
    f = Factory()
    tree = f.tree('<Delay delay_msec="100"><AlwaysSuccess/></Delay>')
    assert tree.tick() == R
    f.advance(50)
    status = tree.tick()
    assert status == R
    while status == R:
        f.advance(1)
        status = tree.tick()
    assert status == S and 80 <= f.clock() * 1000 <= 200


@pytest.mark.parametrize(
    ("gtest", "xml", "expected"),
    [
        ("ForceFailure_ChildSuccess", "<ForceFailure><AlwaysSuccess/></ForceFailure>", F),
        ("ForceFailure_ChildFailure", "<ForceFailure><AlwaysFailure/></ForceFailure>", F),
        ("ForceSuccess_ChildFailure", "<ForceSuccess><AlwaysFailure/></ForceSuccess>", S),
        ("ForceSuccess_ChildSuccess", "<ForceSuccess><AlwaysSuccess/></ForceSuccess>", S),
        ("Inverter_ChildSuccess", "<Inverter><AlwaysSuccess/></Inverter>", F),
        ("Inverter_ChildFailure", "<Inverter><AlwaysFailure/></Inverter>", S),
        ("Inverter_InSequence", "<Sequence><Inverter><AlwaysFailure/></Inverter><AlwaysSuccess/></Sequence>", S),
    ],
)
def test_force_and_invert(gtest, xml, expected):
    """gtest_decorator.cpp Decorator.<gtest>"""
    f = Factory()
    assert tick_while_running(f.tree(xml), f) == expected


def test_keep_running_until_failure():
    """gtest_decorator.cpp Decorator.KeepRunningUntilFailure"""
    f = Factory()
    count = [0]

    def success_then_fail() -> int:
        count[0] += 1
        return S if count[0] < 3 else F

    f.registry.action("SuccessThenFail", success_then_fail)
    tree = f.tree("<KeepRunningUntilFailure><SuccessThenFail/></KeepRunningUntilFailure>")
    assert (tree.tick(), count[0]) == (R, 1)
    assert (tree.tick(), count[0]) == (R, 2)
    assert (tree.tick(), count[0]) == (F, 3)
