"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_try_catch.cpp`` (each test names its gtest).

The gtests register their RUNNING-returning leaves as conditions; btfleet's Conditions never run, so
here they are Actions.
"""

from __future__ import annotations

import pytest

from robot_agent.bt import TreeFileError

from .helpers import F, Factory, R, S, tick_while_running


def scripted(f: Factory, node_id: str, statuses: list[int], then: int) -> list[int]:
    """An action returning ``statuses`` in turn, then ``then`` for ever; the list counts its ticks."""
    count = [0]

    def tick() -> int:
        count[0] += 1
        return statuses[count[0] - 1] if count[0] <= len(statuses) else then

    f.registry.action(node_id, tick)
    return count


@pytest.mark.parametrize(
    ("gtest", "children", "expected", "counts"),
    [
        ("AllTryChildrenSucceed", "<TestA/><TestB/><TestC/>", S, [1, 1, 0]),
        ("FirstChildFails_CatchExecuted", "<AlwaysFailure/><TestA/><TestB/>", F, [0, 1, 0]),
        ("SecondChildFails_CatchExecuted", "<TestA/><AlwaysFailure/><TestB/>", F, [1, 1, 0]),
        ("CatchReturnsFailure_NodeStillReturnsFAILURE", "<AlwaysFailure/><AlwaysFailure/>", F, [0, 0, 0]),
        ("CatchReturnsSuccess_NodeStillReturnsFAILURE", "<AlwaysFailure/><AlwaysSuccess/>", F, [0, 0, 0]),
        ("SingleTryChild_Success", "<TestA/><TestB/>", S, [1, 0, 0]),
        ("ManyTryChildren_ThirdFails", "<TestA/><TestB/><AlwaysFailure/><TestC/>", F, [1, 1, 1]),
    ],
)
def test_try_catch(gtest, children, expected, counts):
    """gtest_try_catch.cpp TryCatchTest.<gtest>"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    assert tick_while_running(f.tree(f"<TryCatch>{children}</TryCatch>"), f) == expected
    assert counters == counts


def test_try_child_running():
    """gtest_try_catch.cpp TryCatchTest.TryChildRunning"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    scripted(f, "RunningThenSuccess", [R], S)
    tree = f.tree("<TryCatch><RunningThenSuccess/><TestA/></TryCatch>")
    assert tree.tick() == R
    assert tick_while_running(tree, f) == S and counters[0] == 0


def test_catch_child_running():
    """gtest_try_catch.cpp TryCatchTest.CatchChildRunning"""
    f = Factory()
    scripted(f, "RunningThenFailure", [R], F)
    tree = f.tree("<TryCatch><AlwaysFailure/><RunningThenFailure/></TryCatch>")
    assert tree.tick() == R
    assert tick_while_running(tree, f) == F


def test_minimum_two_children_parse_time_validation():
    """gtest_try_catch.cpp TryCatchTest.MinimumTwoChildren_ParseTimeValidation"""
    with pytest.raises(TreeFileError, match="at least 2 children"):
        Factory().tree("<TryCatch><AlwaysSuccess/></TryCatch>")


def test_re_execute_after_success():
    """gtest_try_catch.cpp TryCatchTest.ReExecuteAfterSuccess"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    tree = f.tree("<TryCatch><TestA/><TestB/></TryCatch>")
    assert tick_while_running(tree, f) == S and counters[0] == 1
    tree.halt()
    assert tick_while_running(tree, f) == S and counters[:2] == [2, 0]


def test_re_execute_after_failure():
    """gtest_try_catch.cpp TryCatchTest.ReExecuteAfterFailure"""
    f = Factory()
    counters = f.test_tick("Test", 3)
    scripted(f, "FailThenSucceed", [F], S)
    tree = f.tree("<TryCatch><FailThenSucceed/><TestA/></TryCatch>")
    assert tick_while_running(tree, f) == F and counters[0] == 1
    tree.halt()
    assert tick_while_running(tree, f) == S and counters[0] == 1


@pytest.mark.parametrize(("attribute", "catches"), [("", 0), (' catch_on_halt="true"', 1)])
def test_catch_on_halt(attribute, catches):
    """gtest_try_catch.cpp TryCatchTest.CatchOnHalt_Disabled and .CatchOnHalt_Enabled"""
    f = Factory()
    catch = scripted(f, "CountCatch", [], S)
    scripted(f, "AlwaysRunning", [], R)
    tree = f.tree(f"<TryCatch{attribute}><AlwaysRunning/><CountCatch/></TryCatch>")
    assert tree.tick() == R
    tree.halt()
    assert catch[0] == catches


def test_catch_on_halt_not_triggered_when_already_in_catch():
    """gtest_try_catch.cpp TryCatchTest.CatchOnHalt_NotTriggeredWhenAlreadyInCatch"""
    f = Factory()
    catch = scripted(f, "RunningCatch", [], R)
    tree = f.tree('<TryCatch catch_on_halt="true"><AlwaysFailure/><RunningCatch/></TryCatch>')
    assert tree.tick() == R and catch[0] == 1
    tree.halt()
    assert catch[0] == 1


def test_async_catch_completes_inside_sequence():
    """gtest_try_catch.cpp TryCatchTest.AsyncCatchCompletesInsideSequence"""
    f = Factory()
    counters = f.test_tick("Test", 1)
    catch = scripted(f, "AsyncCleanup", [R] * 5, S)
    tree = f.tree("<Sequence><TryCatch><AlwaysFailure/><AsyncCleanup/></TryCatch><TestA/></Sequence>")
    for i in range(5):
        assert tree.tick() == R and catch[0] == i + 1
    assert tree.tick() == F and catch[0] == 6 and counters == [0]
