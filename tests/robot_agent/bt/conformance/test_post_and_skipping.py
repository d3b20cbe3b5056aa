"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_postconditions.cpp`` and ``tests/gtest_skipping.cpp``.

Each test names its gtest.
"""

from __future__ import annotations

from .helpers import AsyncActionTest, F, Factory, K, R, S, tick_while_running


def test_post_conditions_basic():
    """gtest_postconditions.cpp PostConditions.BasicTest"""
    f = Factory()
    tree = f.tree("""<Sequence><Script code="A:=1; B:=1; C:=1; D:=1"/><AlwaysSuccess _onSuccess="B=42"/>
        <ForceSuccess><AlwaysSuccess _failureIf="A!=0" _onFailure="C=42"/></ForceSuccess>
        <ForceSuccess><AlwaysFailure _onFailure="D=42"/></ForceSuccess></Sequence>""")
    assert tick_while_running(tree, f) == S
    assert [tree.blackboard.get(k) for k in "BCD"] == [42, 42, 42]


def test_post_conditions_issue_539():
    """gtest_postconditions.cpp PostConditions.Issue539"""
    f = Factory()
    tree = f.tree("""<Sequence><Script code="x:=0; y:=0"/><RetryUntilSuccessful num_attempts="5">
        <AlwaysFailure _onFailure="x  += 1" _post="y  += 1"/></RetryUntilSuccessful></Sequence>""")
    assert tick_while_running(tree, f) == F
    assert (tree.blackboard.get("x"), tree.blackboard.get("y")) == (5, 5)


def test_post_conditions_issue_601():
    """gtest_postconditions.cpp PostConditions.Issue601"""
    f = Factory()
    tree = f.tree("""<Sequence><Script code="test := 'start'"/><Parallel failure_count="1" success_count="-1">
        <Sleep msec="1000" _onHalted="test = 'halted'" _post="test = 'post'"/><AlwaysFailure/></Parallel>
        </Sequence>""")
    tick_while_running(tree, f)
    assert tree.blackboard.get("test") == "halted"


def test_skipping_sequence():
    """gtest_skipping.cpp SkippingLogic.Sequence"""
    f = Factory()
    counters = f.test_tick("Test", 2)
    tree = f.tree("""<Sequence><Script code="A:=1"/><TestA _successIf="A==2" _failureIf="A!=1" _skipIf="A==1"/>
        <TestB/></Sequence>""")
    assert tick_while_running(tree, f) == S and counters == [0, 1]


def test_skip_all():
    """gtest_skipping.cpp SkippingLogic.SkipAll"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    tree = f.tree('<Sequence><TestA _skipIf="A==1"/><TestB _skipIf="A&lt;2"/><TestC _skipIf="A&gt;0"/></Sequence>')
    tree.blackboard.set("A", 1)
    assert tick_while_running(tree, f) == K and counters == [0, 0, 0]


def test_skip_subtree():
    """gtest_skipping.cpp SkippingLogic.SkipSubtree"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    tree = f.tree("""<root BTCPP_format="4" main_tree_to_execute="main"><BehaviorTree ID="main"><Sequence>
        <TestA/><Script code=" data:=true "/><SubTree ID="sub" _skipIf="data"/></Sequence></BehaviorTree>
        <BehaviorTree ID="sub"><TestB/></BehaviorTree></root>""")
    tree.blackboard.set("A", 1)
    assert tick_while_running(tree, f) == S and counters[:2] == [1, 0]


def test_reactive_single_child():
    """gtest_skipping.cpp SkippingLogic.ReactiveSingleChild (it must not throw; the child is skipped)"""
    f = Factory()
    tree = f.tree('<ReactiveSequence><AlwaysSuccess _skipIf="flag"/></ReactiveSequence>')
    tree.blackboard.set("flag", True)
    assert tick_while_running(tree, f) == K


def test_skipping_reactive_sequence():
    """gtest_skipping.cpp SkippingLogic.SkippingReactiveSequence"""
    f = Factory()
    counters = f.test_tick("Test", 2)
    expected_a = 0
    for value, leaf in ((50, "TestA"), (10, "TestB")):
        tree = f.tree(f"""<ReactiveSequence><Script code=" value:={value} "/>
            <{leaf} _skipIf="value &lt; 25"/><AsyncActionTest/></ReactiveSequence>""")
        for _ in range(3):
            status = R
            while status == R:
                status = tree.tick()
                expected_a += leaf == "TestA"
                f.advance(15)
            assert status == S
    assert counters == [expected_a, 0]
    assert AsyncActionTest.default_ms == 100


def test_while_skip():
    """gtest_skipping.cpp SkippingLogic.WhileSkip"""
    f = Factory()
    counters = f.test_tick("Test", 2)
    for doit, leaf in (("true", "TestA"), ("false", "TestB")):
        tree = f.tree(
            f'<Sequence><Script code=" doit:={doit} "/><Sequence><{leaf} _while="doit"/></Sequence></Sequence>'
        )
        assert tick_while_running(tree, f) == S
    assert counters == [1, 0]
