"""The seed's three decorators (Algorithms 4-6) under BehaviorTree.CPP's names, and KeepRunningUntilFailure.

``Inverter`` (the seed's Invert, ``!``) swaps SUCCESS and FAILURE; ``ForceSuccess`` (Success) and
``ForceFailure`` (Failure) replace any finished status. RUNNING and SKIPPED pass through all three.
``KeepRunningUntilFailure`` returns RUNNING after every success of its child and FAILURE after a failure.
"""

from __future__ import annotations

from ..node import Decorator, bad_status
from ..status import COMPLETED, FAILURE, RUNNING, SKIPPED, SUCCESS


def bad_child_status(node, value):
    return bad_status(node.children[0], value)


class Inverter(Decorator):
    type_id = "Inverter"

    def tick(self) -> int:
        self.status = RUNNING
        s = self._child_tick()
        self._child_status = s
        if s == SUCCESS:
            self.reset_child()
            self.status = FAILURE
            return FAILURE
        if s == FAILURE:
            self.reset_child()
            self.status = SUCCESS
            return SUCCESS
        if (s == RUNNING and s is not True) or s == SKIPPED:
            return s
        raise bad_child_status(self, s)


class _Force(Decorator):
    result = SUCCESS

    def tick(self) -> int:
        self.status = RUNNING
        s = self._child_tick()
        self._child_status = s
        if s in COMPLETED:
            self.reset_child()
            self.status = self.result
            return self.result
        if (s == RUNNING and s is not True) or s == SKIPPED:
            return s
        raise bad_child_status(self, s)


class ForceSuccess(_Force):
    type_id = "ForceSuccess"
    result = SUCCESS


class ForceFailure(_Force):
    type_id = "ForceFailure"
    result = FAILURE


class KeepRunningUntilFailure(Decorator):
    type_id = "KeepRunningUntilFailure"

    def tick(self) -> int:
        self.status = RUNNING
        s = self._child_tick()
        self._child_status = s
        if s == FAILURE:
            self.reset_child()
            self.status = FAILURE
            return FAILURE
        if s == SUCCESS:
            self.reset_child()
            return RUNNING
        if s in (RUNNING, SKIPPED):
            return RUNNING  # BehaviorTree.CPP returns its own status, RUNNING since the tick began
        raise bad_child_status(self, s)
