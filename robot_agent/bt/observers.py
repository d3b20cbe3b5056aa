"""Observers: per-tick status-change hooks for logging, the live monitor and coverage.

An observer is any callable ``observer(tree, changes)``; ``changes`` is a list of ``(node id, status)``
whose status differs from the previous tick's snapshot (nodes a tick did not reach count as IDLE).
A tree with no observer never builds snapshots, so observing costs nothing when nobody observes.

``BlackboardMonitor`` is not a per-tick observer: its owner asks it for a ``BtBlackboard`` message when
it wants one, and it answers with what changed (throttled in the tree's clock, values made JSON-safe).
"""

from __future__ import annotations

import logging
import math
import numbers
from collections import defaultdict
from typing import Any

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


# ---- the blackboard, as a monitor sees it --------------------------------------------------------------
#: Limits of a monitor's copy: longer strings and lists are cut, keys shortened, entries capped.
BB_STR_MAX = 200
BB_LIST_MAX = 16
BB_KEY_MAX = 64
_INT_MAX = 2**53


def _safe_scalar(value: Any) -> Any:
    """A number, bool, None or short string for ``value``: what JSON and ``BtBlackboard`` can carry."""
    kind = type(value)
    if kind is str and len(value) <= BB_STR_MAX:  # the common cases first: ABC checks cost microseconds
        return value
    if kind is float and math.isfinite(value) and abs(value) <= 1e12:
        return round(value, 4)
    if value is None or kind is bool:
        return value
    if isinstance(value, numbers.Integral):
        value = int(value)
        return value if -_INT_MAX <= value <= _INT_MAX else str(value)
    if isinstance(value, numbers.Real):
        value = float(value)
        if not math.isfinite(value) or abs(value) > 1e12:
            return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
        return round(value, 4)
    text = value if isinstance(value, str) else str(value)
    return text if len(text) <= BB_STR_MAX else text[: BB_STR_MAX - 1] + "…"


def json_safe(value: Any) -> Any:
    """``value`` made JSON-safe for a monitor: scalars as they are, short lists of scalars, others as text."""
    if isinstance(value, list | tuple):
        return [_safe_scalar(v) for v in value[:BB_LIST_MAX]]  # a nested list becomes its text
    return _safe_scalar(value)


def subtree_scopes(tree: Tree) -> list[tuple[str, Any]]:
    """(SubTree label, its blackboard scope) for every SubTree node of ``tree``."""
    return [(tree.label_of(n), n.scope) for n in tree.nodes if getattr(n, "scope", None) is not None]


def blackboard_items(tree: Tree, scopes: list[tuple[str, Any]] | None = None) -> dict[str, Any]:
    """Every scope's entries: the root's by their names, a subtree's as ``<SubTree label>/<key>``."""
    out = {str(k)[:BB_KEY_MAX]: v for k, v in tree.blackboard.local_items().items()}
    for prefix, scope in subtree_scopes(tree) if scopes is None else scopes:
        for k, v in scope.local_items().items():
            out[f"{prefix}/{k}"[:BB_KEY_MAX]] = v
    return out


class BlackboardMonitor:
    """Turns a tree's blackboard into ``BtBlackboard`` messages: changes only, throttled in the tree's
    (simulated) time, and a keyframe now and then so a monitor that joins late sees every entry."""

    def __init__(self, robot: str, *, period_s: float = 0.5, keyframe_s: float = 10.0, max_entries: int = 64):
        self.robot = robot
        self.period_s = period_s
        self.keyframe_s = keyframe_s
        self.max_entries = max_entries
        self._sent: dict[str, Any] = {}
        self._next_at = -math.inf
        self._keyframe_at = -math.inf
        self._scopes: tuple[Tree, list] | None = None  # a tree's SubTree scopes, found once

    def message(self, tree: Tree):
        """The message for this tick, or None (not due yet, or nothing changed)."""
        from protocol.messages.bt import BtBlackboard

        now = float(tree.clock())
        if now < self._next_at:
            return None
        self._next_at = now + self.period_s
        if self._scopes is None or self._scopes[0] is not tree:
            self._scopes = (tree, subtree_scopes(tree))
        items = blackboard_items(tree, self._scopes[1])
        keys = sorted(items)
        truncated = max(0, len(keys) - self.max_entries)
        snap = {k: json_safe(items[k]) for k in keys[: self.max_entries]}
        full = now >= self._keyframe_at
        if full:
            self._keyframe_at = now + self.keyframe_s
            entries, removed = snap, []
        else:
            entries = {k: v for k, v in snap.items() if k not in self._sent or self._sent[k] != v}
            removed = [k for k in self._sent if k not in snap]
            if not entries and not removed:
                return None
        self._sent = snap
        return BtBlackboard(robot=self.robot, tick=tree.tick_count, t=now, entries=entries, removed=removed,
                            full=full, truncated=truncated)  # fmt: skip
