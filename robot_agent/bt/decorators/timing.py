"""Timeout and Delay, on the tree's clock (simulated time; never the wall clock).

``Timeout msec``: fail, halting the child, once the child has been RUNNING for ``msec`` since the node
started (0: no limit). ``Delay delay_msec``: return RUNNING until ``delay_msec`` has passed since the node
started, then tick the child until it finishes. BehaviorTree.CPP runs a timer thread; here the time is
checked when the node is ticked, and a delay of 0 wakes the tree at once, as the timer would.
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import input_port
from ..status import COMPLETED, FAILURE, RUNNING


class _Timer(Decorator):
    """A node timed on the tree's clock from when it started (``_started``; ``_t0``, the start's time)."""

    _started = False
    _t0 = 0.0

    def compile(self, tree) -> None:
        super().compile(tree)
        self._clock = tree.clock

    def _start(self, now: float, msec: float) -> float:
        """Start the node at ``now``; returns ``msec`` in seconds."""
        self._started = True
        self.status = RUNNING
        self._t0 = now
        return msec / 1000.0

    def _relay(self) -> int:
        """Tick the child as the node's status; the node starts again once the child finished."""
        s = self.relay()
        if s in COMPLETED:
            self._started = False
        return s

    def halt(self) -> None:
        self._started = False
        super().halt()


class Timeout(_Timer):
    type_id = "Timeout"
    ports = (input_port("msec", int, description="time limit in milliseconds of simulated time"),)

    def __init__(self, name: str | None = None, msec: int = 1000) -> None:
        super().__init__(name)
        self._msec = msec
        self._limit = 0.0
        self._child_running = False

    def tick(self) -> int:
        self._child_status = -1
        msec = self.get_input("msec", self._msec)
        now = self._clock()
        if not self._started:
            self._limit = self._start(now, msec)
            self._child_running = False
        elif self._limit > 0 and self._child_running and now - self._t0 >= self._limit:
            self.reset_child()
            self._started = self._child_running = False
            self.status = FAILURE
            return FAILURE
        s = self._relay()
        self._child_running = s == RUNNING
        return s

    def halt(self) -> None:
        self._child_running = False
        super().halt()


class Delay(_Timer):
    type_id = "Delay"
    ports = (input_port("delay_msec", int, description="milliseconds of simulated time before the child runs"),)
    _wait = 0.0

    def tick(self) -> int:
        self._child_status = -1
        msec = self.get_input("delay_msec")
        now = self._clock()
        if not self._started:
            self._wait = self._start(now, msec)
            if self._wait <= 0:
                self.wake_up()  # the timer fires at once and wakes the tree
            return RUNNING
        if now - self._t0 < self._wait:
            return RUNNING
        return self._relay()
