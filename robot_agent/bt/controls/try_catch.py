"""TryCatch (BehaviorTree.CPP 4.10): the first children are a Sequence (the try block); when one fails,
the last child (the catch block) runs to its end and the node fails. With ``catch_on_halt`` a halt while
the try block runs ticks the catch block once (halting it if it keeps running).
"""

from __future__ import annotations

from ..errors import TickError
from ..node import bad_status
from ..ports import input_port
from ..status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS
from ._common import Recording


class TryCatch(Recording):
    type_id = "TryCatch"
    arity = (2, None)
    ports = (input_port("catch_on_halt", bool, False, "tick the catch child when halted in the try block"),)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._idx = 0
        self._skipped = 0
        self._in_catch = False

    def tick(self) -> int:
        if self._n < 2:
            raise TickError(f"TryCatch {self.name!r} needs at least 2 children")
        if self.status == IDLE:
            self._skipped = 0
            self._in_catch = False
        self.status = RUNNING
        self._seen = {}
        return self._step()

    def _step(self) -> int:
        tries = self._n - 1
        if self._in_catch:
            if self.tick_child(tries) == RUNNING:
                return RUNNING
            return self._done(FAILURE)
        while self._idx < tries:
            s = self.tick_child(self._idx)
            if s == RUNNING:
                return RUNNING
            if s == FAILURE:
                self.reset_children()
                self._idx = 0
                self._in_catch = True
                return self._step()
            if s == SKIPPED:
                self._skipped += 1
            elif s != SUCCESS:
                raise bad_status(self.children[self._idx], s)
            self._idx += 1
        all_skipped = self._skipped == tries
        self._skipped = 0
        if all_skipped:
            self.reset_children()
            self._idx = 0
            return SKIPPED
        return self._done(SUCCESS)

    def _done(self, status: int) -> int:
        self.reset_children()
        self._idx = 0
        self._in_catch = False
        self.status = status
        return status

    def halt(self) -> None:
        if self.get_input("catch_on_halt", False) and not self._in_catch and self.status not in (IDLE, SKIPPED):
            for i in range(self._n - 1):
                self.halt_child(i)
            if self._ticks[-1]() == RUNNING:
                self.halt_child(self._n - 1)
        self._idx = 0
        self._skipped = 0
        self._in_catch = False
        super().halt()
