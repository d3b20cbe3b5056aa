"""BlackboardMonitor: a tree's blackboard as ``BtBlackboard`` messages (changes only, throttled in the
tree's clock, JSON-safe values, keyframes), on the real runtime with subtree scopes."""

from __future__ import annotations

import math

from protocol import decode, encode
from protocol.codec import to_json
from protocol.messages import BtBlackboard
from robot_agent.bt import ManualClock
from robot_agent.bt.builder import load_tree
from robot_agent.bt.observers import BB_LIST_MAX, BB_STR_MAX, BlackboardMonitor, blackboard_items, json_safe
from tests.robot_agent.bt.test_xml import DATA, mission_registry


def _tree(clock):
    return load_tree(DATA / "mission.xml", mission_registry([]), clock=clock)


def test_values_become_json_safe():
    assert json_safe(3) == 3 and json_safe(True) is True and json_safe(None) is None
    assert json_safe(0.123456789) == 0.1235
    assert json_safe(math.inf) == "Infinity" and json_safe(-math.inf) == "-Infinity" and json_safe(math.nan) == "NaN"
    assert json_safe(2**60) == str(2**60)
    assert len(json_safe("x" * 1000)) == BB_STR_MAX
    assert json_safe(list(range(100))) == list(range(BB_LIST_MAX))
    assert json_safe((1.0, [2, 3], {"a": 1})) == [1.0, "[2, 3]", "{'a': 1}"]
    assert json_safe({"a": 1}) == "{'a': 1}" and json_safe(object()).startswith("<object")


def test_subtree_scopes_are_prefixed_with_their_subtree():
    tree = _tree(ManualClock())
    tree.tick()
    items = blackboard_items(tree)
    assert items["target"] == "dock-3" and items["arrival"] == "dock-3@0.8"
    scoped = [k for k in items if "/" in k]
    assert scoped and all(k.split("/")[0] in {tree.label_of(n) for n in tree.nodes} for k in scoped)


def test_changes_only_throttled_in_simulated_time_with_keyframes():
    clock = ManualClock()
    tree = _tree(clock)
    mon = BlackboardMonitor("r1", period_s=0.5, keyframe_s=10.0)
    tree.tick()
    first = mon.message(tree)
    assert first.full and first.entries["target"] == "dock-3" and first.removed == []
    clock.advance(0.1)
    tree.blackboard["speed"] = 1.5
    assert mon.message(tree) is None  # within the period: nothing, however much changed
    clock.advance(0.5)
    second = mon.message(tree)
    assert not second.full and second.entries == {"speed": 1.5} and second.removed == []
    clock.advance(0.5)
    assert mon.message(tree) is None  # nothing changed
    tree.blackboard._data.pop("speed")
    tree.blackboard["odd"] = {1, 2}
    clock.advance(0.5)
    third = mon.message(tree)
    assert third.removed == ["speed"] and third.entries == {"odd": "{1, 2}"}
    clock.advance(10.0)
    key = mon.message(tree)
    assert key.full and set(key.entries) == set(blackboard_items(tree))
    # what the robot sends decodes on the wire and is JSON as it is
    assert decode(encode(key), BtBlackboard) == key
    assert '"odd":"{1, 2}"' in to_json(key)


def test_a_crowded_blackboard_is_capped_and_says_so():
    clock = ManualClock()
    tree = _tree(clock)
    for i in range(100):
        tree.blackboard[f"k{i:03d}"] = i
    msg = BlackboardMonitor("r1", max_entries=64).message(tree)
    assert len(msg.entries) == 64 and msg.truncated == len(blackboard_items(tree)) - 64
    assert decode(encode(msg), BtBlackboard) == msg
