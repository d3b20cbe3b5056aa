"""Sequence family (the seed's Algorithm 2: fail or run as soon as a child does, succeed when all do).

* ``Sequence`` (BehaviorTree.CPP): a RUNNING child is resumed on the next tick without re-ticking the
  children before it; a failure restarts from the first child.
* ``ReactiveSequence``: every tick starts again from the first child, exactly the seed's Algorithm 2 ticked
  from the root each time; a child left RUNNING by an earlier tick is halted when an earlier child stops it.
* ``SequenceWithMemory``: like Sequence, but a failure does not restart: the failed child is ticked again.
"""

from __future__ import annotations

from ..status import FAILURE, RUNNING, SUCCESS
from ._common import Chain, bad_status


class Sequence(Chain):
    type_id = "Sequence"
    passing = SUCCESS

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._idx = 0
        self._running = False

    def tick(self) -> int:
        start = self._idx
        ticks = self._ticks if start == 0 else self._ticks[start:]
        for k, t in enumerate(ticks, start):  # noqa: B007 (k names the child that stopped the loop)
            s = t()
            if s != 2:
                break
        else:
            self._first = start
            self._last = self._n - 1
            self._idx = 0
            self._running = False
            return SUCCESS
        self._first = start
        self._last = k
        if s == 1 and s is not True:
            self._idx = k
            self._running = True
            return RUNNING
        if s == 3:
            self._idx = 0
            self._running = False
            return FAILURE
        raise bad_status(self, k, s)

    def halt(self) -> None:
        if self._running:
            self._running = False
            self.children[self._idx].halt()
        self._idx = 0


class SequenceWithMemory(Sequence):
    type_id = "SequenceWithMemory"

    def tick(self) -> int:
        start = self._idx
        ticks = self._ticks if start == 0 else self._ticks[start:]
        for k, t in enumerate(ticks, start):  # noqa: B007 (k names the child that stopped the loop)
            s = t()
            if s != 2:
                break
        else:
            self._first = start
            self._last = self._n - 1
            self._idx = 0
            self._running = False
            return SUCCESS
        self._first = start
        self._last = k
        if s == 1 and s is not True:
            self._idx = k
            self._running = True
            return RUNNING
        if s == 3:
            # the failed child is where the next tick starts: done children are not redone
            self._idx = k
            self._running = False
            return FAILURE
        raise bad_status(self, k, s)

    def halt(self) -> None:
        # BehaviorTree.CPP keeps the index on halt, too: completed children stay completed
        if self._running:
            self._running = False
            self.children[self._idx].halt()


class ReactiveSequence(Chain):
    type_id = "ReactiveSequence"
    passing = SUCCESS

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._run = -1  # the child left RUNNING, if any

    def tick(self) -> int:
        for k, t in enumerate(self._ticks):  # noqa: B007 (k names the child that stopped the loop)
            s = t()
            if s != 2:
                break
        else:
            self._last = self._n - 1
            self._run = -1
            return SUCCESS
        self._last = k
        prev = self._run
        if s == 1 and s is not True:
            if prev > k:
                self.children[prev].halt()
            self._run = k
            return RUNNING
        if s == 3:
            if prev > k:
                self.children[prev].halt()
            self._run = -1
            return FAILURE
        raise bad_status(self, k, s)

    def halt(self) -> None:
        if self._run >= 0:
            self.children[self._run].halt()
            self._run = -1
