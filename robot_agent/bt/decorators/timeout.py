"""Timeout: fail (halting the child) when the child stays RUNNING for ``msec`` of simulated time.

Time comes from the tree's clock, a callable its owner supplies (the world's simulation clock, in
seconds); never the wall clock. The timer starts when the node is ticked from IDLE.
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import input_port
from ..status import COMPLETED, FAILURE, RUNNING
from .basic import bad_child_status


class Timeout(Decorator):
    type_id = "Timeout"
    ports = (input_port("msec", int, description="time limit in milliseconds of simulated time"),)

    def __init__(self, name: str | None = None, msec: int = 1000) -> None:
        super().__init__(name)
        self._msec = msec
        self._started = False
        self._t0 = 0.0

    def compile(self, tree) -> None:
        super().compile(tree)
        self._dynamic = "msec" in self._refs
        self._limit = 0.0 if self._dynamic else self.get_input("msec", self._msec) / 1000.0
        self._clock = tree.clock

    def tick(self) -> int:
        now = self._clock()
        if not self._started:
            self._started = True
            self._t0 = now
            if self._dynamic:
                self._limit = self.get_input("msec") / 1000.0
        elif now - self._t0 >= self._limit:
            self._started = False
            self._child_status = -1
            self.child.halt()
            return FAILURE
        s = self._child_tick()
        self._child_status = s
        if s == RUNNING and s is not True:
            return RUNNING
        if s in COMPLETED:
            self._started = False
            return s
        raise bad_child_status(self, s)

    def halt(self) -> None:
        self._started = False
        self.child.halt()
