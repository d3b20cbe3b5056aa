"""Ported from BehaviorTree.CPP 4.10 ``tests/gtest_loop.cpp`` (each test names its gtest)."""

from __future__ import annotations

from collections import deque

import pytest

from robot_agent.bt import LoopBool, LoopDouble, LoopInt, LoopString, input_port

from .helpers import F, Factory, K, S, tick_while_running


def recording(kind) -> tuple[Factory, list]:
    f = Factory()
    received: list = []

    def record(node) -> int:
        received.append(node.get_input("value"))
        return S

    f.registry.action("Record", record, ports=[input_port("value", kind)])
    return f, received


@pytest.mark.parametrize(
    ("gtest", "loop", "kind", "queue", "expected"),
    [
        ("StaticIntQueue", "LoopInt", int, "1;2;3;4;5", [1, 2, 3, 4, 5]),
        ("StaticDoubleQueue", "LoopDouble", float, "1.5;2.5;3.5", [1.5, 2.5, 3.5]),
        ("StaticStringQueue", "LoopString", str, "hello;world;test", ["hello", "world", "test"]),
        ("BoolQueue", "LoopBool", bool, "true;false;true", [True, False, True]),
    ],
)
def test_static_queue(gtest, loop, kind, queue, expected):
    """gtest_loop.cpp LoopNode.<gtest>"""
    f, received = recording(kind)
    tree = f.tree(f'<{loop} queue="{queue}" value="{{val}}"><Record value="{{val}}"/></{loop}>')
    assert tick_while_running(tree, f) == S and received == expected


@pytest.mark.parametrize(("if_empty", "expected"), [("SUCCESS", S), ("FAILURE", F), ("SKIPPED", K)])
def test_empty_queue(if_empty, expected):
    """gtest_loop.cpp LoopNode.EmptyQueue_ReturnsSuccess, _ReturnsFailure and _ReturnsSkipped"""
    f = Factory()
    counters = f.test_tick("Count", 1)
    tree = f.tree(f'<LoopInt queue="" if_empty="{if_empty}" value="{{val}}"><CountA/></LoopInt>')
    assert tick_while_running(tree, f) == expected and counters == [0]


def test_child_failure_stops_loop():
    """gtest_loop.cpp LoopNode.ChildFailure_StopsLoop"""
    f = Factory()
    ticks = [0]

    def fail_on_third() -> int:
        ticks[0] += 1
        return F if ticks[0] == 3 else S

    f.registry.action("FailOnThird", fail_on_third)
    tree = f.tree('<LoopInt queue="1;2;3;4;5" value="{val}"><FailOnThird/></LoopInt>')
    assert tick_while_running(tree, f) == F and ticks == [3]


@pytest.mark.parametrize(("gtest", "value"), [("DynamicQueueFromBlackboard", deque([10, 20, 30])),
                                              ("VectorInput_Issue969", [10, 20, 30])])  # fmt: skip
def test_queue_from_blackboard(gtest, value):
    """gtest_loop.cpp LoopNode.<gtest> (a deque is BehaviorTree.CPP's shared queue, a list its vector)"""
    f, received = recording(int)
    tree = f.tree('<LoopInt queue="{my_queue}" value="{val}"><Record value="{val}"/></LoopInt>')
    tree.blackboard.set("my_queue", value)
    assert tick_while_running(tree, f) == S and received == [10, 20, 30]
    assert len(value) == (0 if isinstance(value, deque) else 3)


@pytest.mark.parametrize("source", ["literal", "vector"])
def test_restart_after_completion(source):
    """gtest_loop.cpp LoopNode.RestartAfterCompletion and .RestartAfterCompletion_VectorFromBlackboard"""
    f = Factory()
    counters = f.test_tick("Count", 1)
    queue = "1;2;3" if source == "literal" else "{my_vector}"
    tree = f.tree(f'<LoopInt queue="{queue}" value="{{val}}"><CountA/></LoopInt>')
    for _ in range(2):
        if source == "vector":
            tree.blackboard.set("my_vector", [1, 2, 3])
        counters[0] = 0
        assert tick_while_running(tree, f) == S and counters == [3]
        tree.halt()


@pytest.mark.parametrize(
    ("gtest", "cls", "text", "expected"),
    [
        ("ConvertFromString_Int", LoopInt, "1;2;3;4;5", [1, 2, 3, 4, 5]),
        ("ConvertFromString_Double", LoopDouble, "1.1;2.2;3.3", [1.1, 2.2, 3.3]),
        ("ConvertFromString_Bool", LoopBool, "true;false;true;false", [True, False, True, False]),
        ("ConvertFromString_String", LoopString, "foo;bar;baz", ["foo", "bar", "baz"]),
    ],
)
def test_convert_from_string(gtest, cls, text, expected):
    """gtest_loop.cpp LoopNode.<gtest>"""
    assert cls()._parse(text) == expected
