"""Repeat and RetryUntilSuccessful, as in BehaviorTree.CPP 4: interruptible between cycles.

After a cycle whose child finished at its first tick, the node returns RUNNING and asks the tree to tick
again at once (``wake_up``), so one ``Tree.tick`` still runs every cycle of a synchronous child, but a
Parallel or a reactive parent gets its turn between two cycles. A child that was RUNNING before and now
finishes is counted and the loop goes on in the same tick. -1 repeats forever (each cycle a wake-up, so
the tree's bound on wake-ups ends a tick). The count is read on every tick (a ``{key}`` may change it).
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import input_port
from ..status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS
from .basic import bad_child_status


class _Loop(Decorator):
    count_port = ""
    reads_child_status = True
    #: The child status that counts one cycle; reaching the limit returns it, and ``ends`` stops the loop.
    counts: int
    ends: int

    def __init__(self, name: str | None = None, count: int = 1) -> None:
        super().__init__(name)
        self._limit = count
        self._done = 0

    def halt(self) -> None:
        self._done = 0
        super().halt()

    def tick(self) -> int:
        limit = self.get_input(self.count_port, self._limit)
        counts = self.counts
        self._child_status = -1
        looping = self._done < limit or limit == -1
        self.status = RUNNING
        while looping:
            prev = self.child.status
            s = self._child_tick()
            self._child_status = s
            if s == counts:
                self._done += 1
                if counts == FAILURE:  # RetryUntilSuccessful reads its count again after a failure
                    limit = self.get_input(self.count_port, limit)
                looping = self._done < limit or limit == -1
                self.reset_child()
                if prev == IDLE and looping and self.tree.wake_enabled:
                    self.wake_up()
                    return RUNNING
            elif s == self.ends:
                self._done = 0
                self.reset_child()
                self.status = s
                return s
            elif s == RUNNING and s is not True:
                return RUNNING
            elif s == SKIPPED:
                self.reset_child()
                return SKIPPED
            else:
                raise bad_child_status(self, s)
        self._done = 0
        self.status = counts
        return counts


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
