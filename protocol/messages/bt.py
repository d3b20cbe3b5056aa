"""Live behavior-tree status for monitors, and the tree itself with node ids."""

from __future__ import annotations

import enum
from typing import Annotated

import msgspec

from .common import Count, Id, Message, SimTime


class NodeStatus(enum.IntEnum):
    """A node's status, as BehaviorTree.CPP numbers them."""

    IDLE = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3


class BtNode(msgspec.Struct, kw_only=True, array_like=True):
    """One node of a served tree: id (index in depth-first order), parent id, type and name."""

    id: Count
    parent: Annotated[int, msgspec.Meta(ge=-1)]
    type: str
    name: str


class BtTree(Message, kw_only=True):
    """A robot's tree: its BehaviorTree.CPP XML and its nodes with ids."""

    robot: Id
    xml: str
    nodes: list[BtNode] = []


class BtStatus(Message, kw_only=True):
    """The status changes of one tick, compact: ``changes`` is a list of (node id, status).

    With ``full`` the message is a keyframe: ``changes`` lists every node the tick reached and every
    other node is IDLE, so a monitor that joins mid-run (or missed a tick) knows the whole tree again.
    """

    robot: Id
    tick: Count
    t: SimTime
    root: NodeStatus
    changes: list[tuple[Count, NodeStatus]] = []
    full: bool = False


class BtTreeRequest(Message, kw_only=True):
    """Ask a robot's tree queryable for its tree."""

    with_xml: bool = True
