"""Node statuses: ``Status`` is an ``IntEnum``; the hot path compares plain ints taken from it.

The numbers are BehaviorTree.CPP's and the protocol's (``protocol.messages.bt.NodeStatus``), so a status
travels to a monitor without translation. ``IDLE``, ``RUNNING``, ... are ``int(Status.X)``: comparing an
int with an ``IntEnum`` member leaves CPython's fast int path, which a tick of a hundred nodes would feel.
"""

from __future__ import annotations

from typing import Final

from protocol.messages.bt import NodeStatus as Status

IDLE: Final = int(Status.IDLE)
RUNNING: Final = int(Status.RUNNING)
SUCCESS: Final = int(Status.SUCCESS)
FAILURE: Final = int(Status.FAILURE)
SKIPPED: Final = int(Status.SKIPPED)

#: SUCCESS and FAILURE: the statuses of a node that finished.
COMPLETED: Final = frozenset((SUCCESS, FAILURE))

NAMES = tuple(s.name for s in sorted(Status))
_BY_NAME = {n.lower(): i for i, n in enumerate(NAMES)}


def status_name(status: int) -> str:
    """``"SUCCESS"`` for 2, and so on."""
    return NAMES[status]


def parse_status(text: str) -> int:
    """``"success"``/``"SUCCESS"`` -> 2; raises ``ValueError`` naming the allowed words."""
    try:
        return _BY_NAME[str(text).strip().lower()]
    except KeyError:
        raise ValueError(f"unknown status {text!r}: use success, failure, running, skipped or idle") from None


def node_status(text: str) -> int:
    """A port of type ``BT::NodeStatus``: ``SUCCESS``, ``FAILURE``, ``RUNNING``, ``SKIPPED`` or ``IDLE``."""
    return parse_status(text)


node_status.cpp_type = "BT::NodeStatus"


__all__ = [
    "COMPLETED",
    "FAILURE",
    "IDLE",
    "NAMES",
    "RUNNING",
    "SKIPPED",
    "SUCCESS",
    "Status",
    "node_status",
    "parse_status",
    "status_name",
]
