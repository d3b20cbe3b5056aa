"""The seed's three decorators (Algorithms 4-6), under BehaviorTree.CPP's names.

``Inverter`` (the seed's Invert, ``!``) swaps SUCCESS and FAILURE; ``ForceSuccess`` (Success) and
``ForceFailure`` (Failure) replace any finished status. RUNNING passes through all three.
"""

from __future__ import annotations

from ..errors import TickError
from ..node import Decorator
from ..status import COMPLETED, FAILURE, NAMES, RUNNING, SUCCESS


def bad_child_status(node, value) -> TickError:
    shown = NAMES[value] if type(value) is int and 0 <= value < len(NAMES) else repr(value)
    child = node.children[0]
    return TickError(
        f"{child.name!r} ({child.type_id}) returned {shown}; a node must return RUNNING, SUCCESS or FAILURE"
    )


class Inverter(Decorator):
    type_id = "Inverter"

    def tick(self) -> int:
        s = self._child_tick()
        self._child_status = s
        if s == SUCCESS:
            return FAILURE
        if s == FAILURE:
            return SUCCESS
        if s == RUNNING and s is not True:
            return RUNNING
        raise bad_child_status(self, s)


class ForceSuccess(Decorator):
    type_id = "ForceSuccess"

    def tick(self) -> int:
        s = self._child_tick()
        self._child_status = s
        if s in COMPLETED:
            return SUCCESS
        if s == RUNNING and s is not True:
            return RUNNING
        raise bad_child_status(self, s)


class ForceFailure(Decorator):
    type_id = "ForceFailure"

    def tick(self) -> int:
        s = self._child_tick()
        self._child_status = s
        if s in COMPLETED:
            return FAILURE
        if s == RUNNING and s is not True:
            return RUNNING
        raise bad_child_status(self, s)
