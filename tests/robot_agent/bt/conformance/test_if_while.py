"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_if_then_else.cpp`` and ``tests/gtest_while_do_else.cpp``.

Each test names its gtest. Two differences, both on purpose: a wrong number of children is refused when
the tree is built (BehaviorTree.CPP builds the tree and throws at the first tick), and a condition that
returns RUNNING is registered here as an Action (btfleet's Conditions never run).
"""

from __future__ import annotations

import pytest

from robot_agent.bt import TreeFileError

from .helpers import F, Factory, R, S, tick_while_running

CASES = [
    ("ConditionTrue_ThenBranch", "<{n}><AlwaysSuccess/><TestA/><TestB/></{n}>", S, [1, 0]),
    ("ConditionFalse_ElseBranch", "<{n}><AlwaysFailure/><TestA/><TestB/></{n}>", S, [0, 1]),
    ("ConditionFalse_TwoChildren_ReturnsFailure", "<{n}><AlwaysFailure/><TestA/></{n}>", F, [0, 0]),
    ("ThenBranchFails", "<{n}><AlwaysSuccess/><AlwaysFailure/><TestA/></{n}>", F, [0, 0]),
    ("ElseBranchFails", "<{n}><AlwaysFailure/><TestA/><AlwaysFailure/></{n}>", F, [0, 0]),
]


@pytest.mark.parametrize("control", ["IfThenElse", "WhileDoElse"])
@pytest.mark.parametrize(("gtest", "xml", "expected", "counts"), CASES)
def test_branches(control, gtest, xml, expected, counts):
    """gtest_if_then_else.cpp IfThenElseTest.<gtest> and gtest_while_do_else.cpp WhileDoElseTest.<gtest>
    (DoBranchFails is ThenBranchFails's twin)"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    assert tick_while_running(f.tree(xml.format(n=control)), f) == expected
    assert counters[:2] == counts


@pytest.mark.parametrize("control", ["IfThenElse", "WhileDoElse"])
def test_condition_running(control):
    """gtest_if_then_else.cpp IfThenElseTest.ConditionRunning and
    gtest_while_do_else.cpp WhileDoElseTest.ConditionRunning"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    ticks = [0]

    def running_then_success() -> int:
        ticks[0] += 1
        return R if ticks[0] == 1 else S

    f.registry.action("RunningThenSuccess", running_then_success)
    tree = f.tree(f"<{control}><RunningThenSuccess/><TestA/><TestB/></{control}>")
    assert tree.tick() == R and counters[:2] == [0, 0]
    assert tick_while_running(tree, f) == S and counters[0] == 1


@pytest.mark.parametrize("control", ["IfThenElse", "WhileDoElse"])
def test_halt_behavior(control):
    """gtest_if_then_else.cpp IfThenElseTest.HaltBehavior, gtest_while_do_else.cpp WhileDoElseTest.HaltBehavior"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    tree = f.tree(f"<{control}><AlwaysSuccess/><TestA/><TestB/></{control}>")
    assert tick_while_running(tree, f) == S and counters[0] == 1
    tree.halt()
    assert tick_while_running(tree, f) == S and counters[0] == 2


@pytest.mark.parametrize("control", ["IfThenElse", "WhileDoElse"])
@pytest.mark.parametrize("children", ["<AlwaysSuccess/>", "<AlwaysSuccess/><TestA/><TestB/><TestC/>"])
def test_invalid_child_count(control, children):
    """gtest_if_then_else.cpp IfThenElseTest.InvalidChildCount_One/_Four and the WhileDoElseTest ones"""
    f = Factory()
    f.test_tick("Test", 3)
    with pytest.raises(TreeFileError, match="children"):
        f.tree(f"<{control}>{children}</{control}>")


@pytest.mark.parametrize(("first", "counts"), [(F, [0, 1]), (S, [1, 0])])
def test_while_do_else_condition_changes(first, counts):
    """gtest_while_do_else.cpp WhileDoElseTest.ConditionChanges_HaltsElse and .ConditionChanges_HaltsDo"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    calls = [0]

    def toggle() -> bool:
        calls[0] += 1
        return (first == S) if calls[0] == 1 else (first != S)

    f.registry.condition("ToggleCondition", toggle)
    tree = f.tree("<WhileDoElse><ToggleCondition/><TestA/><TestB/></WhileDoElse>")
    assert tick_while_running(tree, f) == S and counters[:2] == counts
