"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_reactive.cpp`` (each test names its gtest)."""

from __future__ import annotations

import pytest

from robot_agent.bt import StatefulAction, TreeFileError

from .helpers import F, Factory, R, S, tick_while_running


def test_running_children():
    """gtest_reactive.cpp Reactive.RunningChildren"""
    f = Factory()
    counters = f.test_tick("Test", 6)
    tree = f.tree("""<ReactiveSequence><Sequence name="first"><TestA/><TestB/><TestC/></Sequence>
        <AsyncSequence name="second"><TestD/><TestE/><TestF/></AsyncSequence></ReactiveSequence>""")
    status, count = R, 0
    while status == R and count < 100:
        count += 1
        status = tree.tick_exactly_once()
    assert count != 100 and status == S
    assert counters == [3, 3, 3, 1, 1, 1]


def test_issue_587():
    """gtest_reactive.cpp Reactive.Issue587"""
    f = Factory()
    counters = f.test_tick("Test", 2)
    tree = f.tree("""<Sequence><Script code="test := false"/><ReactiveSequence>
        <RetryUntilSuccessful name="Retry 1" num_attempts="-1" _skipIf="test ">
          <TestA name="Success 1" _onSuccess="test = true"/></RetryUntilSuccessful>
        <RetryUntilSuccessful name="Retry 2" num_attempts="5"><AlwaysFailure name="Failure 2"/>
        </RetryUntilSuccessful></ReactiveSequence></Sequence>""")
    tick_while_running(tree, f)
    assert counters[0] == 1


def test_test_logging():
    """gtest_reactive.cpp Reactive.TestLogging (statistics read from the snapshots instead of TreeObserver)"""
    f = Factory()
    counters = f.test_tick("Test", 1)
    tree = f.tree("""<ReactiveSequence><TestA name="testA"/><AlwaysSuccess name="success"/>
        <Sleep msec="100"/></ReactiveSequence>""")
    successes = {"testA": 0, "success": 0}

    def observe(t, changes):
        for label, status in t.statuses_by_label().items():
            if label in successes and status == "SUCCESS":
                successes[label] += 1

    tree.add_observer(observe)
    assert tick_while_running(tree, f) == S
    assert counters[0] >= 5
    assert successes == {"testA": counters[0], "success": counters[0]}


def test_two_async_nodes_in_reactive_sequence():
    """gtest_reactive.cpp Reactive.TwoAsyncNodesInReactiveSequence"""
    f = Factory()
    f.test_tick("Test", 6)
    with pytest.raises(TreeFileError, match="more than one async child"):
        f.tree("""<ReactiveSequence><AsyncSequence name="first"><TestA/><TestB/><TestC/></AsyncSequence>
            <AsyncSequence name="second"><TestD/><TestE/><TestF/></AsyncSequence></ReactiveSequence>""")


def test_reactive_sequence_first_child_fails():
    """gtest_reactive.cpp Reactive.ReactiveSequence_FirstChildFails"""
    f = Factory()
    counters = f.test_tick("Test", 2)
    tree = f.tree("<ReactiveSequence><AlwaysFailure/><TestA/></ReactiveSequence>")
    assert tick_while_running(tree, f) == F and counters[0] == 0


def test_reactive_sequence_halt_on_condition_change():
    """gtest_reactive.cpp Reactive.ReactiveSequence_HaltOnConditionChange"""
    f = Factory()
    state = {"ok": True, "ticks": 0, "halted": False}
    f.registry.condition("DynamicCondition", lambda: state["ok"])

    class TrackingAction(StatefulAction):
        def on_start(self):
            state["ticks"] += 1
            return R

        def on_running(self):
            state["ticks"] += 1
            return R

        def on_halted(self):
            state["halted"] = True

    f.registry.register("TrackingAction", TrackingAction)
    tree = f.tree("<ReactiveSequence><DynamicCondition/><TrackingAction/></ReactiveSequence>")
    assert tree.tick() == R and state["ticks"] >= 1 and not state["halted"]
    assert tree.tick() == R
    state["ok"] = False
    assert tree.tick() == F and state["halted"]


@pytest.mark.parametrize(
    ("gtest", "xml", "expected", "ticks"),
    [
        ("ReactiveFallback_FirstChildSucceeds", "<ReactiveFallback><AlwaysSuccess/><TestA/></ReactiveFallback>", S, 0),
        ("ReactiveFallback_SecondChildSucceeds", "<ReactiveFallback><AlwaysFailure/><TestA/></ReactiveFallback>", S, 1),
        (
            "ReactiveFallback_AllChildrenFail",
            "<ReactiveFallback><AlwaysFailure/><AlwaysFailure/><AlwaysFailure/></ReactiveFallback>",
            F,
            0,
        ),
    ],
)
def test_reactive_fallback(gtest, xml, expected, ticks):
    """gtest_reactive.cpp Reactive.<gtest>"""
    f = Factory()
    counters = f.test_tick("Test", 2)
    tree = f.tree(xml)
    assert tick_while_running(tree, f) == expected and counters[0] == ticks


def test_reactive_sequence_all_children_succeed():
    """gtest_reactive.cpp Reactive.ReactiveSequence_AllChildrenSucceed"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    tree = f.tree("<ReactiveSequence><TestA/><TestB/><TestC/></ReactiveSequence>")
    assert tick_while_running(tree, f) == S and counters == [1, 1, 1]


def test_reactive_sequence_re_evaluates_on_every_tick():
    """gtest_reactive.cpp Reactive.ReactiveSequence_ReEvaluatesOnEveryTick"""
    f = Factory()
    count = [0]

    def counting() -> bool:
        count[0] += 1
        return True

    f.registry.condition("CountingCondition", counting)
    tree = f.tree('<ReactiveSequence><CountingCondition/><Sleep msec="50"/></ReactiveSequence>')
    assert tick_while_running(tree, f) == S and count[0] >= 2


def test_pre_tick_hooks_equivalent():
    """gtest_reactive.cpp Reactive.PreTickHooks: the hook turns both AlwaysFailure into SUCCESS; the same
    tree with _successIf="true" on them (our stand-in for a pre-tick callback) succeeds after the Sleep."""
    f = Factory()
    tree = f.tree("""<ReactiveSequence><AlwaysFailure name="failureA" _successIf="true"/>
        <AlwaysFailure name="failureB" _successIf="true"/><Sleep msec="100"/></ReactiveSequence>""")
    assert tick_while_running(tree, f) == S
