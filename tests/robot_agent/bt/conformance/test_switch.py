"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_switch.cpp`` (each test names its gtest)."""

from __future__ import annotations

import pytest

from robot_agent.bt.controls.switch import same_case

from .helpers import F, Factory, I, R, S, node, statuses

SWITCH = """<Switch2 name="simple_switch" variable="{my_var}" case_1="1" case_2="42">
  <AsyncActionTest name="action_1"/><AsyncActionTest name="action_42"/><AsyncActionTest name="action_default"/>
</Switch2>"""
ACTIONS = ("action_1", "action_42", "action_default")


def switch(value: str | None = None):
    """The gtest's fixture, actions of 200 ms, with ``my_var`` set to ``value`` unless None."""
    f = Factory()
    tree = f.fixture(SWITCH)
    for name in ACTIONS:
        node(tree, name).ms = 200
    if value is not None:
        tree.blackboard.set("my_var", value)
    return f, tree


def finish(f, tree) -> None:
    """300 ms later every action is done: all idle again, and the switch succeeded."""
    f.advance(300)
    tree.execute_root()
    assert statuses(tree, *ACTIONS) == [I, I, I] and node(tree, "simple_switch").status == S


@pytest.mark.parametrize(
    ("gtest", "value", "running"),
    [("DefaultCase", None, [I, I, R]), ("Case1", "1", [R, I, I]), ("Case2", "42", [I, R, I]),
     ("CaseNone", "none", [I, I, R])],
)  # fmt: skip
def test_cases(gtest, value, running):
    """gtest_switch.cpp SwitchTest.<gtest>"""
    f, tree = switch(value)
    assert tree.execute_root() == R and statuses(tree, *ACTIONS) == running
    f.advance(300)
    assert tree.execute_root() == S and statuses(tree, *ACTIONS) == [I, I, I]


def test_case_switch_to_default():
    """gtest_switch.cpp SwitchTest.CaseSwitchToDefault"""
    f, tree = switch("1")
    assert tree.execute_root() == R and statuses(tree, *ACTIONS) == [R, I, I]
    f.advance(20)
    assert tree.execute_root() == R and statuses(tree, *ACTIONS) == [R, I, I]
    f.advance(20)
    tree.blackboard.set("my_var", "")
    f.advance(20)
    assert statuses(tree, *ACTIONS) == [R, I, I] and node(tree, "simple_switch").status == R
    f.advance(20)
    assert tree.execute_root() == R and statuses(tree, *ACTIONS) == [I, I, R]
    finish(f, tree)


def test_case_switch_to_action_2():
    """gtest_switch.cpp SwitchTest.CaseSwitchToAction2"""
    f, tree = switch("1")
    assert tree.execute_root() == R and statuses(tree, *ACTIONS) == [R, I, I]
    tree.blackboard.set("my_var", "42")
    f.advance(20)
    assert tree.execute_root() == R and statuses(tree, *ACTIONS) == [I, R, I]
    finish(f, tree)


def test_action_failure():
    """gtest_switch.cpp SwitchTest.ActionFailure"""
    f, tree = switch("1")
    state = tree.execute_root()
    node(tree, "action_1").result = F
    assert state == R and statuses(tree, *ACTIONS) == [R, I, I]
    f.advance(300)
    assert tree.execute_root() == F and statuses(tree, *ACTIONS) == [I, I, I]


def test_string_equality_rejects_trailing_characters():
    """gtest_switch.cpp SwitchStringEquality.RejectsTrailingCharacters"""
    for a, b in (("5", "5"), ("5", "5.0"), ("42", "42"), ("-7", "-7")):
        assert same_case(a, b, {})
    for a, b in (("5abc", "5"), ("42xxxx", "42"), ("1.0junk", "1.0"), ("5 ", "5"), ("none", "1")):
        assert not same_case(a, b, {})
