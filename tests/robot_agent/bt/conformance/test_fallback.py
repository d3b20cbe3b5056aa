"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_fallback.cpp`` (each test names its gtest)."""

from __future__ import annotations

import pytest

from .helpers import F, Factory, I, R, S, node, statuses

SIMPLE = "<Fallback><ConditionTest name='condition'/><AsyncActionTest name='action'/></Fallback>"
REACTIVE = """<ReactiveFallback><ConditionTest name="condition_1"/><ConditionTest name="condition_2"/>
  <AsyncActionTest name="action_1"/></ReactiveFallback>"""
COMPLEX = """<Fallback><Fallback name="fallback_conditions"><ConditionTest name="condition_1"/>
  <ConditionTest name="condition_2"/></Fallback><Fallback name="fallback_actions">
  <AsyncActionTest name="action_1"/><AsyncActionTest name="action_2"/></Fallback></Fallback>"""
ALL = ("fallback_conditions", "condition_1", "condition_2", "fallback_actions", "action_1", "action_2")


def test_simple_fallback_condition_true():
    """gtest_fallback.cpp SimpleFallbackTest.ConditionTrue"""
    tree = Factory().fixture(SIMPLE)
    assert tree.execute_root() == S and statuses(tree, "condition", "action") == [I, I]


@pytest.mark.parametrize("gtest", ["SimpleFallbackTest.ConditionChangeWhileRunning",
                                   "SimpleFallbackWithMemoryTest.ConditionTurnToTrue"])  # fmt: skip
def test_simple_fallback_condition_changes_while_running(gtest):
    """gtest_fallback.cpp SimpleFallbackTest.ConditionChangeWhileRunning and
    SimpleFallbackWithMemoryTest.ConditionTurnToTrue (the same fixture: a Fallback resumes its RUNNING child)"""
    tree = Factory().fixture(SIMPLE)
    node(tree, "condition").result = F
    assert tree.execute_root() == R and statuses(tree, "condition", "action") == [F, R]
    node(tree, "condition").result = S
    assert tree.execute_root() == R and statuses(tree, "condition", "action") == [F, R]


@pytest.mark.parametrize("which", ["condition_1", "condition_2"])
def test_reactive_fallback_condition_to_true(which):
    """gtest_fallback.cpp ReactiveFallbackTest.Condition1ToTrue and ReactiveFallbackTest.Condition2ToTrue"""
    tree = Factory().fixture(REACTIVE)
    node(tree, "condition_1").result = node(tree, "condition_2").result = F
    assert tree.execute_root() == R
    assert statuses(tree, "condition_1", "condition_2", "action_1") == [I, I, R]
    node(tree, which).result = S
    assert tree.execute_root() == S
    assert statuses(tree, "condition_1", "condition_2", "action_1") == [I, I, I]


def test_simple_fallback_with_memory_condition_false():
    """gtest_fallback.cpp SimpleFallbackWithMemoryTest.ConditionFalse"""
    tree = Factory().fixture(SIMPLE)
    node(tree, "condition").result = F
    assert tree.execute_root() == R and statuses(tree, "condition", "action") == [F, R]


@pytest.mark.parametrize("failing", [(), ("condition_1",)])
def test_complex_fallback_with_memory_succeeds(failing):
    """gtest_fallback.cpp ComplexFallbackWithMemoryTest.ConditionsTrue and .Condition1False"""
    tree = Factory().fixture(COMPLEX)
    for name in failing:
        node(tree, name).result = F
    assert tree.execute_root() == S and statuses(tree, *ALL) == [I] * 6


def test_complex_fallback_with_memory_conditions_false():
    """gtest_fallback.cpp ComplexFallbackWithMemoryTest.ConditionsFalse"""
    tree = Factory().fixture(COMPLEX)
    node(tree, "condition_1").result = node(tree, "condition_2").result = F
    assert tree.execute_root() == R and statuses(tree, *ALL) == [F, I, I, R, R, I]


@pytest.mark.parametrize("which", ["condition_1", "condition_2"])
def test_complex_fallback_with_memory_condition_to_true(which):
    """gtest_fallback.cpp ComplexFallbackWithMemoryTest.Conditions1ToTrue and .Conditions2ToTrue"""
    tree = Factory().fixture(COMPLEX)
    node(tree, "condition_1").result = node(tree, "condition_2").result = F
    tree.execute_root()
    node(tree, which).result = S
    assert tree.execute_root() == R and statuses(tree, *ALL) == [F, I, I, R, R, I]


def test_complex_fallback_with_memory_action_1_failed():
    """gtest_fallback.cpp ComplexFallbackWithMemoryTest.Action1Failed"""
    f = Factory()
    tree = f.fixture(COMPLEX)
    node(tree, "action_1").result = F
    node(tree, "condition_1").result = node(tree, "condition_2").result = F
    tree.execute_root()
    tree.execute_root()
    f.advance(500)
    assert tree.execute_root() == R and statuses(tree, *ALL) == [F, I, I, R, F, R]
