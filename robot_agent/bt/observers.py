"""Observers: per-tick status-change hooks for logging, the live monitor and coverage.

An observer is any callable ``observer(tree, changes)``; ``changes`` is a list of ``(node id, status)``
whose status differs from the previous tick's snapshot (nodes a tick did not reach count as IDLE).
A tree with no observer never builds snapshots, so observing costs nothing when nobody observes.
"""

from __future__ import annotations

import logging
from collections import defaultdict

from .status import NAMES
from .tree import Tree

log = logging.getLogger("btfleet.bt")


class ChangeLogger:
    """Logs every status change: ``tick 12: CanContinue SUCCESS -> FAILURE``."""

    def __init__(self, logger: logging.Logger = log, level: int = logging.DEBUG) -> None:
        self.logger = logger
        self.level = level
        self._last: dict[int, int] = {}

    def __call__(self, tree: Tree, changes: list[tuple[int, int]]) -> None:
        for node_id, status in changes:
            before = NAMES[self._last.get(node_id, 0)]
            self._last[node_id] = status
            self.logger.log(
                self.level,
                "tick %d: %s %s -> %s",
                tree.tick_count,
                tree.label_of(tree.nodes[node_id]),
                before,
                NAMES[status],
            )


class Coverage:
    """Which nodes were ever reached, and with which statuses: ``counts[node id][status]``."""

    def __init__(self) -> None:
        self.counts: dict[int, dict[int, int]] = defaultdict(lambda: defaultdict(int))

    def __call__(self, tree: Tree, changes: list[tuple[int, int]]) -> None:
        for node_id, status in tree.last_snapshot.items():
            self.counts[node_id][status] += 1

    def never_reached(self, tree: Tree) -> list[str]:
        return [tree.label_of(n) for n in tree.nodes if n.id not in self.counts]


class ChangeRecorder:
    """Keeps ``(tick, root status, changes)`` for every tick: what a live ``BtStatus`` message carries."""

    def __init__(self) -> None:
        self.ticks: list[tuple[int, int, list[tuple[int, int]]]] = []

    def __call__(self, tree: Tree, changes: list[tuple[int, int]]) -> None:
        self.ticks.append((tree.tick_count, tree.status, list(changes)))


def bt_status_message(robot: str, tree: Tree, changes: list[tuple[int, int]], full: bool = False):
    """A ``protocol`` ``BtStatus`` for this tick (``t`` is the tree's clock, the simulation time).

    With ``full`` it is a keyframe of the last tick's whole snapshot (``changes`` is then ignored): send
    one every few seconds so monitors that joined late or missed a message see the whole tree.
    """
    from protocol.messages.bt import BtStatus, NodeStatus

    pairs = sorted(tree.last_snapshot.items()) if full else changes
    return BtStatus(
        robot=robot,
        tick=tree.tick_count,
        t=float(tree.clock()),
        root=NodeStatus(tree.status),
        changes=[(i, NodeStatus(s)) for i, s in pairs],
        full=full,
    )


def bt_tree_message(robot: str, tree: Tree, xml: str = ""):
    """A ``protocol`` ``BtTree``: the XML and every node with its id, parent, type and name."""
    from protocol.messages.bt import BtNode, BtTree

    nodes = [BtNode(id=i, parent=p, type=t, name=n) for i, p, t, n in tree.node_table()]
    return BtTree(robot=robot, xml=xml, nodes=nodes)
