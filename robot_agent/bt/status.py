"""Node statuses: plain ints in the hot path, ``Status`` for display.

The numbers are BehaviorTree.CPP's and the protocol's (``protocol.messages.bt.NodeStatus``),
so a status travels to a monitor without translation.
"""

from __future__ import annotations

from protocol.messages.bt import NodeStatus as Status

IDLE = 0
RUNNING = 1
SUCCESS = 2
FAILURE = 3

NAMES = ("IDLE", "RUNNING", "SUCCESS", "FAILURE")
_BY_NAME = {n.lower(): i for i, n in enumerate(NAMES)}


def status_name(status: int) -> str:
    """``"SUCCESS"`` for 2, and so on."""
    return NAMES[status]


def parse_status(text: str) -> int:
    """``"success"``/``"SUCCESS"`` -> 2; raises ``ValueError`` naming the allowed words."""
    try:
        return _BY_NAME[str(text).strip().lower()]
    except KeyError:
        raise ValueError(f"unknown status {text!r}: use success, failure, running or idle") from None


__all__ = ["FAILURE", "IDLE", "NAMES", "RUNNING", "SUCCESS", "Status", "parse_status", "status_name"]
