"""Fallback family, the seed's Selector (Algorithm 1: succeed or run as soon as a child does, fail when all fail).

``Fallback`` resumes a RUNNING child (BehaviorTree.CPP); ``ReactiveFallback`` starts from the first child
on every tick, the seed's Selector ticked from the root each time, halting a child left RUNNING when an
earlier child now decides.
"""

from __future__ import annotations

from ..status import FAILURE, RUNNING, SUCCESS
from ._common import Chain, bad_status


class Fallback(Chain):
    type_id = "Fallback"
    passing = FAILURE

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._idx = 0
        self._running = False

    def tick(self) -> int:
        start = self._idx
        ticks = self._ticks if start == 0 else self._ticks[start:]
        for k, t in enumerate(ticks, start):  # noqa: B007 (k names the child that stopped the loop)
            s = t()
            if s != 3:
                break
        else:
            self._first = start
            self._last = self._n - 1
            self._idx = 0
            self._running = False
            return FAILURE
        self._first = start
        self._last = k
        if s == 1 and s is not True:
            self._idx = k
            self._running = True
            return RUNNING
        if s == 2:
            self._idx = 0
            self._running = False
            return SUCCESS
        raise bad_status(self, k, s)

    def halt(self) -> None:
        if self._running:
            self._running = False
            self.children[self._idx].halt()
        self._idx = 0


class ReactiveFallback(Chain):
    type_id = "ReactiveFallback"
    passing = FAILURE

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._run = -1

    def tick(self) -> int:
        for k, t in enumerate(self._ticks):  # noqa: B007 (k names the child that stopped the loop)
            s = t()
            if s != 3:
                break
        else:
            self._last = self._n - 1
            self._run = -1
            return FAILURE
        self._last = k
        prev = self._run
        if s == 1 and s is not True:
            if prev > k:
                self.children[prev].halt()
            self._run = k
            return RUNNING
        if s == 2:
            if prev > k:
                self.children[prev].halt()
            self._run = -1
            return SUCCESS
        raise bad_status(self, k, s)

    def halt(self) -> None:
        if self._run >= 0:
            self.children[self._run].halt()
            self._run = -1
