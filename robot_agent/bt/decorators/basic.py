"""The seed's three decorators (Algorithms 4-6) under BehaviorTree.CPP's names, and KeepRunningUntilFailure.

``Inverter`` (the seed's Invert, ``!``) swaps SUCCESS and FAILURE; ``ForceSuccess`` (Success) and
``ForceFailure`` (Failure) replace any finished status. RUNNING and SKIPPED pass through all three.
``KeepRunningUntilFailure`` returns RUNNING after every success of its child and FAILURE after a failure.
All four map their child's status through one table (``_Mapped``); the child is reset once it finished.
"""

from __future__ import annotations

from ..node import Decorator, bad_status
from ..status import FAILURE, RUNNING, SKIPPED, SUCCESS


def bad_child_status(node, value):
    return bad_status(node.children[0], value)


class _Mapped(Decorator):
    """Returns ``on_success``/``on_failure`` when the child finished, ``on_skipped`` when it was skipped."""

    on_success = SUCCESS
    on_failure = FAILURE
    on_skipped = SKIPPED

    def tick(self) -> int:
        self.status = RUNNING
        s = self._child_tick()
        self._child_status = s
        if s in (SUCCESS, FAILURE):
            self.reset_child()
            r = self.on_success if s == SUCCESS else self.on_failure
            self.status = r
            return r
        if s == RUNNING and s is not True:
            return RUNNING
        if s == SKIPPED:
            return self.on_skipped
        raise bad_child_status(self, s)


class Inverter(_Mapped):
    type_id = "Inverter"
    on_success, on_failure = FAILURE, SUCCESS


class ForceSuccess(_Mapped):
    type_id = "ForceSuccess"
    on_success, on_failure = SUCCESS, SUCCESS


class ForceFailure(_Mapped):
    type_id = "ForceFailure"
    on_success, on_failure = FAILURE, FAILURE


class KeepRunningUntilFailure(_Mapped):
    type_id = "KeepRunningUntilFailure"
    # BehaviorTree.CPP returns its own status for a skipped child: RUNNING, set when the tick began
    on_success, on_failure, on_skipped = RUNNING, FAILURE, RUNNING
