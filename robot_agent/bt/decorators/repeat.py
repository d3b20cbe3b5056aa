"""Repeat and RetryUntilSuccessful, as in BehaviorTree.CPP.

A finite count loops inside one tick while the child finishes at once (BehaviorTree.CPP does the same).
With -1 (forever) the node returns RUNNING after each finished cycle instead, so one tick always ends:
BehaviorTree.CPP would spin forever on a synchronous child there.
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import input_port
from ..status import FAILURE, RUNNING, SUCCESS
from .basic import bad_child_status


class _Loop(Decorator):
    count_port = ""

    def __init__(self, name: str | None = None, count: int = 1) -> None:
        super().__init__(name)
        self._limit = count
        self._done = 0

    def compile(self, tree) -> None:
        super().compile(tree)
        # a {key} is read when a new loop starts; a literal once, now
        self._dynamic = self.count_port in self._refs
        if not self._dynamic:
            self._limit = self.get_input(self.count_port, self._limit)

    def _start(self) -> None:
        if self._dynamic and self._done == 0:
            self._limit = self.get_input(self.count_port)

    def halt(self) -> None:
        self._done = 0
        self.child.halt()

    #: The child status that counts one cycle; reaching the limit returns it, and ``ends`` stops the loop.
    counts: int
    ends: int

    def tick(self) -> int:
        if self._dynamic:
            self._start()
        limit, counts, ends = self._limit, self.counts, self.ends
        if limit != -1 and self._done >= limit:
            self._child_status = -1
            self._done = 0
            return counts
        while True:
            s = self._child_tick()
            self._child_status = s
            if s == counts:
                self._done += 1
                if limit == -1:
                    return RUNNING
                if self._done >= limit:
                    self._done = 0
                    return counts
            elif s == ends:
                self._done = 0
                return ends
            elif s == RUNNING and s is not True:
                return RUNNING
            else:
                raise bad_child_status(self, s)


class Repeat(_Loop):
    """Tick the child until it has succeeded ``num_cycles`` times; fail as soon as it fails."""

    type_id = "Repeat"
    count_port = "num_cycles"
    ports = (input_port("num_cycles", int, description="repetitions (-1: forever)"),)
    counts, ends = SUCCESS, FAILURE


class RetryUntilSuccessful(_Loop):
    """Tick the child again after each failure, up to ``num_attempts`` tries; succeed when it does."""

    type_id = "RetryUntilSuccessful"
    count_port = "num_attempts"
    ports = (input_port("num_attempts", int, description="attempts (-1: forever)"),)
    counts, ends = FAILURE, SUCCESS
