"""IfThenElse and WhileDoElse: a condition child picks the branch (2 or 3 children).

``IfThenElse`` ticks the condition once, then keeps ticking the chosen branch while it runs; without an
else branch a failed condition fails the node. ``WhileDoElse`` ticks the condition on every tick and
halts the branch that is no longer chosen (reactive). Both are BehaviorTree.CPP 4's.
"""

from __future__ import annotations

from ..errors import TickError
from ..status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS
from ._common import Recording


class IfThenElse(Recording):
    reads_own_status = False
    type_id = "IfThenElse"
    arity = (2, 3)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._branch = 0

    def tick(self) -> int:
        self.status = RUNNING
        self._seen = {}
        if self._branch == 0:
            cond = self.tick_child(0)
            if cond == RUNNING:
                return RUNNING
            if cond == SUCCESS:
                self._branch = 1
            elif cond == FAILURE:
                if self._n == 3:
                    self._branch = 2
                else:
                    self.status = FAILURE
                    return FAILURE
        if self._branch > 0:
            s = self.tick_child(self._branch)
            if s == RUNNING:
                return RUNNING
            self.reset_children()
            self._branch = 0
            if s != SKIPPED:
                self.status = s
            return s
        raise TickError(f"IfThenElse {self.name!r}: its condition returned {cond}, not SUCCESS or FAILURE")

    def halt(self) -> None:
        self._branch = 0
        super().halt()


class WhileDoElse(Recording):
    reads_own_status = False
    type_id = "WhileDoElse"
    arity = (2, 3)

    def tick(self) -> int:
        self.status = RUNNING
        self._seen = {}
        cond = self.tick_child(0)
        if cond == RUNNING:
            return RUNNING
        s = IDLE
        if cond == SUCCESS:
            if self._n == 3:
                self.halt_child(2)
            s = self.tick_child(1)
        elif cond == FAILURE:
            if self._n == 3:
                self.halt_child(1)
                s = self.tick_child(2)
            else:
                s = FAILURE
        if s == RUNNING:
            return RUNNING
        if s == IDLE:
            raise TickError(f"WhileDoElse {self.name!r}: its condition returned SKIPPED")
        self.reset_children()
        if s != SKIPPED:
            self.status = s
        return s
