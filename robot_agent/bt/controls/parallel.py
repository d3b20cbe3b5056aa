"""Parallel and ParallelAll: tick every child that has not finished yet.

``Parallel`` (the seed's Algorithm 3 by default) succeeds when ``success_count`` children succeeded
(-1: all) and fails when ``failure_count`` failed (default 1) or success is out of reach; both are checked
after every child, so the node decides "at once", then halts the children still running. A child that
finished is not ticked again until the node finishes or is halted. Skipped children count towards
success when ``success_count`` is negative; all skipped, the node is SKIPPED.

``ParallelAll`` ticks every child until all have finished, then fails when at least ``max_failures`` of
them failed (-1: all).

Thresholds are read on every tick (a ``{key}`` may change them) and a count that the children can never
reach is a ``TickError``, as BehaviorTree.CPP throws.
"""

from __future__ import annotations

from ..errors import TickError
from ..node import bad_status
from ..ports import input_port
from ..status import FAILURE, RUNNING, SKIPPED, SUCCESS
from ._common import Recording


def _threshold(value: int, n: int) -> int:
    return max(n + value + 1, 0) if value < 0 else value


class Parallel(Recording):
    reads_own_status = False
    type_id = "Parallel"
    ports = (
        input_port("success_count", int, -1, "children that must succeed (-1: all)"),
        input_port("failure_count", int, 1, "children that may fail before the node fails (-1: all)"),
    )

    def __init__(self, name: str | None = None, success_count: int = -1, failure_count: int = 1) -> None:
        super().__init__(name)
        self._success_count = success_count
        self._failure_count = failure_count
        self._completed: set[int] = set()
        self._succ = self._fail = 0

    def tick(self) -> int:
        n = self._n
        succ_t = self.get_input("success_count", self._success_count)
        need_s = _threshold(succ_t, n)
        need_f = _threshold(self.get_input("failure_count", self._failure_count), n)
        if n < need_s:
            raise TickError(f"Parallel {self.name!r}: {n} children can never reach success_count {need_s}")
        if n < need_f:
            raise TickError(f"Parallel {self.name!r}: {n} children can never reach failure_count {need_f}")
        self.status = RUNNING
        self._seen = {}
        skipped = 0
        done = self._completed
        for i in range(n):
            if i not in done:
                s = self.tick_child(i)
                if s == SUCCESS:
                    done.add(i)
                    self._succ += 1
                elif s == FAILURE:
                    done.add(i)
                    self._fail += 1
                elif s == SKIPPED:
                    skipped += 1
                elif s != RUNNING or s is True:
                    raise bad_status(self.children[i], s)
            if self._succ >= need_s or (succ_t < 0 and self._succ + skipped >= need_s):
                return self._end(SUCCESS)
            if n - self._fail < need_s or self._fail == need_f:
                return self._end(FAILURE)
        return SKIPPED if skipped == n else RUNNING

    def _end(self, status: int) -> int:
        self._clear()
        self.reset_children()
        self.status = status
        return status

    def _clear(self) -> None:
        self._completed = set()
        self._succ = self._fail = 0

    def halt(self) -> None:
        self._clear()
        super().halt()


class ParallelAll(Recording):
    reads_own_status = False
    type_id = "ParallelAll"
    ports = (input_port("max_failures", int, 1, "failed children that make the node fail (-1: all)"),)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._completed: set[int] = set()
        self._fail = 0

    def tick(self) -> int:
        n = self._n
        need_f = _threshold(self.get_input("max_failures", 1), n)
        if n < need_f:
            raise TickError(f"ParallelAll {self.name!r}: {n} children can never reach max_failures {need_f}")
        self.status = RUNNING
        self._seen = {}
        skipped = 0
        for i in range(n):
            if i in self._completed:
                continue
            s = self.tick_child(i)
            if s == SUCCESS:
                self._completed.add(i)
            elif s == FAILURE:
                self._completed.add(i)
                self._fail += 1
            elif s == SKIPPED:
                skipped += 1
            elif s != RUNNING or s is True:
                raise bad_status(self.children[i], s)
        if skipped == n:
            return SKIPPED
        if skipped + len(self._completed) >= n:
            for i in range(n):
                self.halt_child(i)
            status = FAILURE if self._fail >= need_f else SUCCESS
            self._completed = set()
            self._fail = 0
            self.status = status
            return status
        return RUNNING

    def halt(self) -> None:
        self._completed = set()
        self._fail = 0
        super().halt()
