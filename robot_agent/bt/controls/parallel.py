"""Parallel: ticks every child that has not finished yet, with the seed's sequence policy by default.

The seed's Algorithm 3 fails as soon as one child fails (halting the children still running) and succeeds
when all children succeed. BehaviorTree.CPP's ``success_count`` (default -1: all children) and
``failure_count`` (default 1) generalise it; both are checked after every child, so the node decides
"at once". A child that finished is not ticked again until the Parallel itself finishes or is halted.
"""

from __future__ import annotations

from ..errors import BTError
from ..node import Control
from ..ports import input_port
from ..status import FAILURE, RUNNING, SUCCESS
from ._common import bad_status


class Parallel(Control):
    type_id = "Parallel"
    ports = (
        input_port("success_count", int, -1, "children that must succeed (-1: all)"),
        input_port("failure_count", int, 1, "children that may fail before the node fails (-1: all)"),
    )

    def __init__(self, name: str | None = None, success_count: int = -1, failure_count: int = 1) -> None:
        super().__init__(name)
        self._success_count = success_count
        self._failure_count = failure_count

    def compile(self, tree) -> None:
        super().compile(tree)
        n = self._n
        succ = self.get_input("success_count", self._success_count)
        fail = self.get_input("failure_count", self._failure_count)
        self._need_s = n + succ + 1 if succ < 0 else succ
        self._need_f = n + fail + 1 if fail < 0 else fail
        if not (0 <= self._need_s <= n) or not (0 <= self._need_f <= n):
            raise BTError(
                f"Parallel {self.name!r}: success_count {succ} / failure_count {fail} do not fit {n} children"
            )
        self._done = [False] * n
        self._stat = [-1] * n
        self._succ = 0
        self._fail = 0

    def tick(self) -> int:
        done, stat = self._done, self._stat
        succ, fail = self._succ, self._fail
        need_s, need_f, n = self._need_s, self._need_f, self._n
        for i, t in enumerate(self._ticks):
            if done[i]:
                stat[i] = -1
                continue
            s = t()
            stat[i] = s
            if s == SUCCESS:
                done[i] = True
                succ += 1
            elif s == FAILURE:
                done[i] = True
                fail += 1
            elif s != RUNNING or s is True:
                raise bad_status(self, i, s)
            if succ >= need_s:
                self._finish(i)
                return SUCCESS
            if n - fail < need_s or fail >= need_f:
                self._finish(i)
                return FAILURE
        self._succ, self._fail = succ, fail
        return RUNNING

    def _finish(self, last: int) -> None:
        """Halt the children still running, mark the rest un-ticked, and start afresh next time."""
        stat = self._stat
        for j in range(last + 1, self._n):
            stat[j] = -1
        self._reset()

    def _reset(self) -> None:
        for j, child in enumerate(self.children):
            if not self._done[j]:
                child.halt()
            self._done[j] = False
        self._succ = self._fail = 0

    def halt(self) -> None:
        self._reset()

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        kids = self.children
        for i, s in enumerate(self._stat):
            if s >= 0:
                kids[i].collect(s, out)
