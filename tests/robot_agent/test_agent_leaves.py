"""The shipped tree's leaves are exactly the ones the robot registers, and the tree builds with them."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from robot_agent import leaves, trees


def test_every_leaf_of_the_shipped_tree_is_registered_by_the_robot():
    root = ET.parse(trees.path("robot")).getroot()
    declared = {el.get("ID") for el in root.find("TreeNodesModel")}
    assert declared == set(leaves.LEAF_IDS)
    composites = {"BehaviorTree", "ReactiveSequence", "ReactiveFallback"}
    used = {el.tag for el in root.find("BehaviorTree").iter()} - composites
    assert used == set(leaves.LEAF_IDS)
