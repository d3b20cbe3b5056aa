"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_sequence.cpp`` (each test names its gtest)."""

from __future__ import annotations

import pytest

from .helpers import F, Factory, I, R, S, node, statuses

SIMPLE = "<Sequence><ConditionTest name='condition'/><AsyncActionTest name='action'/></Sequence>"
COMPLEX = """<ReactiveSequence name="root"><Sequence name="sequence_conditions">
  <ConditionTest name="condition_1"/><ConditionTest name="condition_2"/></Sequence>
  <AsyncActionTest name="action_1"/></ReactiveSequence>"""
TRIPLE = """<Sequence><ConditionTest name="condition"/><AsyncActionTest name="action_1"/>
  <SyncActionTest name="action_2"/><AsyncActionTest name="action_3"/></Sequence>"""
TWO_ACTIONS = """<Sequence><Sequence name="sequence_1"><ConditionTest name="condition_1"/>
  <AsyncActionTest name="action_1"/></Sequence><Sequence name="sequence_2"><ConditionTest name="condition_2"/>
  <AsyncActionTest name="action_2"/></Sequence></Sequence>"""
MEMORY = "<SequenceWithMemory><ConditionTest name='condition'/><AsyncActionTest name='action'/></SequenceWithMemory>"
MEMORY_COMPLEX = """<SequenceWithMemory><SequenceWithMemory name="sequence_conditions">
  <ConditionTest name="condition_1"/><ConditionTest name="condition_2"/></SequenceWithMemory>
  <SequenceWithMemory name="sequence_actions"><AsyncActionTest name="action_1"/>
  <AsyncActionTest name="action_2"/></SequenceWithMemory></SequenceWithMemory>"""


def test_simple_sequence_condition_true():
    """gtest_sequence.cpp SimpleSequenceTest.ConditionTrue"""
    tree = Factory().fixture(SIMPLE)
    assert tree.execute_root() == R and node(tree, "action").status == R


def test_simple_sequence_condition_turn_to_false():
    """gtest_sequence.cpp SimpleSequenceTest.ConditionTurnToFalse"""
    tree = Factory().fixture(SIMPLE)
    node(tree, "condition").result = F
    tree.execute_root()
    assert tree.execute_root() == F
    assert statuses(tree, "condition", "action") == [I, I]


def test_complex_sequence_conditions_true():
    """gtest_sequence.cpp ComplexSequenceTest.ComplexSequenceConditionsTrue"""
    tree = Factory().fixture(COMPLEX)
    assert tree.execute_root() == R
    assert statuses(tree, "sequence_conditions", "condition_1", "condition_2", "action_1") == [I, I, I, R]


def test_triple_action():
    """gtest_sequence.cpp SequenceTripleActionTest.TripleAction"""
    f = Factory()
    tree = f.fixture(TRIPLE)
    node(tree, "action_1").ms = node(tree, "action_3").ms = 300
    assert tree.execute_root() == R
    assert statuses(tree, "action_1", "action_2", "action_3") == [R, I, I]
    state, ticks = R, 0
    while state != S and ticks < 1000:
        f.advance(1)
        state = tree.execute_root()
        ticks += 1
    assert state == S and f.clock() <= 0.62
    assert [node(tree, n).tick_count for n in ("condition", "action_1", "action_2", "action_3")] == [1, 1, 1, 1]
    assert statuses(tree, "action_1", "action_2", "action_3") == [I, I, I]


def test_complex_sequence_2_actions_conditions_true():
    """gtest_sequence.cpp ComplexSequence2ActionsTest.ConditionsTrue"""
    f = Factory()
    tree = f.fixture(TWO_ACTIONS)
    tree.execute_root()
    assert tree.execute_root() == R
    names = ("sequence_1", "condition_1", "action_1", "sequence_2", "condition_2", "action_2")
    assert statuses(tree, *names) == [R, S, R, I, I, I]
    f.advance(300)
    assert tree.execute_root() == R
    assert statuses(tree, *names) == [S, I, I, R, S, R]


@pytest.mark.parametrize(
    ("gtest", "condition"), [("Conditions1ToFalse", "condition_1"), ("Conditions2ToFalse", "condition_2")]
)
def test_complex_sequence_conditions_to_false(gtest, condition):
    """gtest_sequence.cpp ComplexSequenceTest.ComplexSequence<gtest>"""
    tree = Factory().fixture(COMPLEX)
    tree.execute_root()
    node(tree, condition).result = F
    assert tree.execute_root() == F
    assert statuses(tree, "sequence_conditions", "condition_1", "condition_2", "action_1") == [I, I, I, I]


def test_simple_sequence_with_memory_condition_true():
    """gtest_sequence.cpp SimpleSequenceWithMemoryTest.ConditionTrue"""
    f = Factory()
    tree = f.fixture(MEMORY)
    state = tree.execute_root()
    f.advance(50)
    assert state == R and statuses(tree, "condition", "action") == [S, R]


def test_simple_sequence_with_memory_condition_turn_to_false():
    """gtest_sequence.cpp SimpleSequenceWithMemoryTest.ConditionTurnToFalse"""
    tree = Factory().fixture(MEMORY)
    assert tree.execute_root() == R and statuses(tree, "condition", "action") == [S, R]
    node(tree, "condition").result = F
    assert tree.execute_root() == R and statuses(tree, "condition", "action") == [S, R]


@pytest.mark.parametrize(("gtest", "flipped"), [("ConditionsTrue", None), ("Conditions1ToFalse", "condition_1")])
def test_complex_sequence_with_memory(gtest, flipped):
    """gtest_sequence.cpp ComplexSequenceWithMemoryTest.<gtest>: a condition that fails once passed is not re-ticked"""
    tree = Factory().fixture(MEMORY_COMPLEX)
    if flipped:
        tree.execute_root()
        node(tree, flipped).result = F
    assert tree.execute_root() == R
    names = ("sequence_conditions", "condition_1", "condition_2", "sequence_actions", "action_1", "action_2")
    assert statuses(tree, *names) == [S, I, I, R, R, I]


def test_sequence_with_memory_issue_636():
    """gtest_sequence.cpp SequenceWithMemoryTest.Issue_636"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    tree = f.tree("""<SequenceWithMemory><Script code=" var := 0 "/><TestA/>
        <ScriptCondition code="var+=1; var >= 5"/><TestB/><TestC/></SequenceWithMemory>""")
    ticks = 1
    res = tree.tick()
    while res != S:
        res = tree.tick()
        ticks += 1
    assert counters == [1, 1, 1] and ticks == 5
