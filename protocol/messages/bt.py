"""Live behavior-tree status for monitors, and the tree itself with node ids."""

from __future__ import annotations

import enum
from typing import Annotated

import msgspec

from .common import Count, Id, Message, SimTime


class NodeStatus(enum.IntEnum):
    """A node's status, as BehaviorTree.CPP numbers them (SKIPPED: a pre-condition skipped the node)."""

    IDLE = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3
    SKIPPED = 4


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


#: A blackboard key as a monitor sees it (a subtree's scope prefixes its keys with ``<subtree>/``).
BbKey = Annotated[str, msgspec.Meta(max_length=64)]
#: One JSON-safe blackboard value: a finite number, a short string, a bool or nothing.
BbScalar = (
    bool
    | Annotated[int, msgspec.Meta(ge=-(2**53), le=2**53)]
    | Annotated[float, msgspec.Meta(ge=-1e12, le=1e12)]
    | Annotated[str, msgspec.Meta(max_length=200)]
    | None
)
#: A value, or a short list of values.
BbValue = BbScalar | Annotated[list[BbScalar], msgspec.Meta(max_length=16)]
#: At most this many entries in one message.
BB_MAX_ENTRIES = 64


class BtBlackboard(Message, kw_only=True):
    """What changed on a robot's blackboard since its last message (``entries`` set, ``removed`` gone).

    With ``full`` it is a keyframe: ``entries`` is the whole blackboard (up to ``BB_MAX_ENTRIES``) and
    ``removed`` is empty. Values are JSON-safe: other types travel as their (shortened) text.
    """

    robot: Id
    tick: Count
    t: SimTime
    entries: Annotated[dict[BbKey, BbValue], msgspec.Meta(max_length=BB_MAX_ENTRIES)] = {}
    removed: Annotated[list[BbKey], msgspec.Meta(max_length=BB_MAX_ENTRIES)] = []
    full: bool = False
    #: Entries left out because the blackboard holds more than ``BB_MAX_ENTRIES``.
    truncated: Count = 0
