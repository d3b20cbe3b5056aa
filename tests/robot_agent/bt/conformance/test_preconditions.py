"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_preconditions.cpp`` (each test names its gtest)."""

from __future__ import annotations

import pytest

from robot_agent.bt import StatefulAction, output_port

from .helpers import Factory, K, R, S, tick_while_running


class KeepRunning(StatefulAction):
    def on_start(self):
        return R

    def on_running(self):
        return R


class SimpleOutput(StatefulAction):
    ports = (output_port("output", bool),)

    def on_start(self):
        self.set_output("output", True)
        return S


def factory(n: int = 4) -> tuple[Factory, list[int]]:
    f = Factory()
    counters = f.test_tick("Test", n)
    f.registry.register("KeepRunning", KeepRunning)
    f.registry.register("SimpleOutput", SimpleOutput)
    return f, counters


PRECONDITION_CASES = [
    ("Integers", "A:=1; B:=1; C:=3", "A==B", "A==C", "A!=C"),
    ("DoubleEquals", " A:=1.1; B:=(1.0+0.1); C:= 2.0 ", "A==B", "A==C", "A!=C"),
]


@pytest.mark.parametrize(("gtest", "script", "a", "b", "c"), PRECONDITION_CASES)
def test_preconditions_decorator_numbers(gtest, script, a, b, c):
    """gtest_preconditions.cpp PreconditionsDecorator.<gtest>"""
    f, counters = factory(3)
    tree = f.tree(f"""<Sequence><Script code="{script}"/>
        <Precondition if="{a}" else="FAILURE"><TestA/></Precondition>
        <Precondition if="{b}" else="SUCCESS"><TestB/></Precondition>
        <Precondition if="{c}" else="FAILURE"><TestC/></Precondition></Sequence>""")
    assert tick_while_running(tree, f) == S and counters == [1, 0, 1]


def test_preconditions_decorator_string_equals():
    """gtest_preconditions.cpp PreconditionsDecorator.StringEquals"""
    f, counters = factory(2)
    tree = f.tree("""<Sequence><Script code="A:='hello'"/><Script code="B:='world'"/><Script code="C:='world'"/>
        <Precondition if=" A==B " else="SUCCESS"><TestA/></Precondition>
        <Precondition if=" B==C " else="FAILURE"><TestB/></Precondition></Sequence>""")
    assert tick_while_running(tree, f) == S and counters == [0, 1]


def test_preconditions_decorator_checks_condition_once():
    """gtest_preconditions.cpp PreconditionsDecorator.ChecksConditionOnce"""
    f, _ = factory()
    tree = f.tree("""<Sequence><Script code="A:=0"/><Script code="B:=0"/>
        <Precondition if=" A==0 " else="FAILURE"><KeepRunning _while="B==0"/></Precondition></Sequence>""")
    assert tree.tick() == R
    tree.blackboard.set("A", 1)
    assert tree.tick() == R
    tree.blackboard.set("B", 1)
    assert tree.tick() == S


def test_preconditions_decorator_can_run_children_multiple_times():
    """gtest_preconditions.cpp PreconditionsDecorator.CanRunChildrenMultipleTimes"""
    f, counters = factory(1)
    tree = f.tree("""<Sequence><Script code="A:=0"/><Script code="B:=0"/><Script code="C:=1"/>
        <Repeat num_cycles="3"><Sequence><Precondition if=" A==0 " else="SUCCESS"><TestA/></Precondition>
        <KeepRunning _while="C==0"/><KeepRunning _while="B==0"/></Sequence></Repeat></Sequence>""")
    bb = tree.blackboard
    assert tree.tick() == R and counters[0] == 1
    bb.set("A", 1), bb.set("B", 1), bb.set("C", 0)
    assert tree.tick() == R and counters[0] == 1
    bb.set("A", 0), bb.set("C", 1)
    assert tree.tick() == S and counters[0] == 2


def test_basic():
    """gtest_preconditions.cpp Preconditions.Basic"""
    f, counters = factory(4)
    tree = f.tree("""<Sequence><Script code="A:=1"/><TestA _successIf="A==1"/><TestB _successIf="A==2"/>
        <Fallback><TestC _failureIf="A==1"/><TestD _failureIf="A!=1"/></Fallback></Sequence>""")
    assert tick_while_running(tree, f) == S and counters == [0, 1, 0, 1]


def test_issue_533():
    """gtest_preconditions.cpp Preconditions.Issue533"""
    f, counters = factory(3)
    tree = f.tree("""<Sequence><TestA _skipIf="A!=1"/><TestB _skipIf="A!=2" _onSuccess="A=1"/>
        <TestC _skipIf="A!=3" _onSuccess="A=2"/></Sequence>""")
    tree.blackboard.set("A", 3)
    for expected in ([0, 0, 1], [0, 1, 1], [1, 1, 1]):
        tree.tick()
        assert counters == expected


def test_issue_585():
    """gtest_preconditions.cpp Preconditions.Issue585 (a StatefulAction in place of the coroutine)"""
    f, _ = factory()
    ticked = []

    class CoroTest(StatefulAction):
        def on_start(self):
            ticked.append(1)
            return R

        def on_running(self):
            ticked.append(1)
            return S if len(ticked) >= 10 else R

    f.registry.register("CoroTest", CoroTest)
    tree = f.tree('<Sequence><Script code="A:=1"/><CoroTest _skipIf="A==1"/></Sequence>')
    tick_while_running(tree, f)
    assert ticked == []


@pytest.mark.parametrize(
    ("gtest", "xml", "ticks"),
    [
        ("Issue615_NoSkipWhenRunning_A",
         '<KeepRunningUntilFailure _skipIf="check == true"><AlwaysSuccess/></KeepRunningUntilFailure>',
         [(False, R), (True, R)]),
        ("Issue615_NoSkipWhenRunning_B", '<KeepRunning _skipIf="check==false"/>', [(False, K), (True, R), (False, R)]),
    ],
)  # fmt: skip
def test_issue_615_no_skip_when_running(gtest, xml, ticks):
    """gtest_preconditions.cpp Preconditions.<gtest>: ``check`` set before each tick, and the tick's status"""
    f, _ = factory()
    tree = f.tree(xml)
    for check, expected in ticks:
        tree.blackboard.set("check", check)
        assert tree.tick() == expected


def test_remapping():
    """gtest_preconditions.cpp Preconditions.Remapping"""
    f, counters = factory(2)
    tree = f.tree("""<root BTCPP_format="4" main_tree_to_execute="Main">
      <BehaviorTree ID="Main"><Sequence><SimpleOutput output="{param}"/><Script code="value:=true"/>
        <SubTree ID="Sub1" param="{param}"/><SubTree ID="Sub1" param="{value}"/><SubTree ID="Sub1" param="true"/>
        <TestA/></Sequence></BehaviorTree>
      <BehaviorTree ID="Sub1"><Sequence><SubTree ID="Sub2" _skipIf="param != true"/></Sequence></BehaviorTree>
      <BehaviorTree ID="Sub2"><TestB/></BehaviorTree></root>""")
    assert tick_while_running(tree, f) == S and counters == [1, 3]


def test_while_calls_on_halt():
    """gtest_preconditions.cpp Preconditions.WhileCallsOnHalt"""
    f, _ = factory()
    tree = f.tree('<Sequence><KeepRunning _while="A==1" _onHalted="B=69"/></Sequence>')
    tree.blackboard.set("A", 1)
    tree.blackboard.set("B", 0)
    assert tree.tick() == R and tree.blackboard.get("B") == 0
    tree.blackboard.set("A", 0)
    assert tree.tick() == K and tree.blackboard.get("B") == 69


def test_skipped_sequence():
    """gtest_preconditions.cpp Preconditions.SkippedSequence"""
    f, _ = factory()
    tree = f.tree('<Sequence><AlwaysSuccess _skipIf="skip"/></Sequence>')
    for skip, expected in ((True, K), (False, S), (True, K), (False, S)):
        tree.blackboard.set("skip", skip)
        assert tick_while_running(tree, f) == expected
