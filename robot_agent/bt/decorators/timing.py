"""Timeout and Delay, on the tree's clock (simulated time; never the wall clock).

``Timeout msec``: fail, halting the child, once the child has been RUNNING for ``msec`` since the node
started (0: no limit). ``Delay delay_msec``: return RUNNING until ``delay_msec`` has passed since the node
started, then tick the child until it finishes. BehaviorTree.CPP runs a timer thread; here the time is
checked when the node is ticked, and a delay of 0 wakes the tree at once, as the timer would.
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import input_port
from ..status import COMPLETED, FAILURE, RUNNING, SKIPPED


class Timeout(Decorator):
    type_id = "Timeout"
    ports = (input_port("msec", int, description="time limit in milliseconds of simulated time"),)

    def __init__(self, name: str | None = None, msec: int = 1000) -> None:
        super().__init__(name)
        self._msec = msec
        self._started = False
        self._t0 = 0.0
        self._limit = 0.0
        self._child_running = False

    def compile(self, tree) -> None:
        super().compile(tree)
        self._clock = tree.clock

    def tick(self) -> int:
        self._child_status = -1
        msec = self.get_input("msec", self._msec)
        now = self._clock()
        if not self._started:
            self._started = True
            self.status = RUNNING
            self._t0 = now
            self._limit = msec / 1000.0
            self._child_running = False
        elif self._limit > 0 and self._child_running and now - self._t0 >= self._limit:
            self.reset_child()
            self._started = self._child_running = False
            self.status = FAILURE
            return FAILURE
        s = self._child_tick()
        self._child_status = s
        self._child_running = s == RUNNING
        if s in COMPLETED:
            self._started = False
            self.reset_child()
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        self._started = self._child_running = False
        super().halt()


class Delay(Decorator):
    type_id = "Delay"
    ports = (input_port("delay_msec", int, description="milliseconds of simulated time before the child runs"),)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._started = False
        self._t0 = 0.0
        self._wait = 0.0

    def compile(self, tree) -> None:
        super().compile(tree)
        self._clock = tree.clock

    def tick(self) -> int:
        self._child_status = -1
        msec = self.get_input("delay_msec")
        now = self._clock()
        if not self._started:
            self._started = True
            self.status = RUNNING
            self._t0 = now
            self._wait = msec / 1000.0
            if self._wait <= 0:
                self.wake_up()  # the timer fires at once and wakes the tree
            return RUNNING
        if now - self._t0 < self._wait:
            return RUNNING
        s = self._child_tick()
        self._child_status = s
        if s in COMPLETED:
            self._started = False
            self.reset_child()
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        self._started = False
        super().halt()
