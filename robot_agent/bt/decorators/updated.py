"""SkipUnlessUpdated and WaitValueUpdate: tick the child only when the blackboard ``entry`` was written
since the node last looked (each write bumps the entry's sequence number, as in BehaviorTree.CPP);
otherwise SKIPPED (SkipUnlessUpdated) or RUNNING (WaitValueUpdate). A child that runs is ticked until it
finishes, whatever the entry does.
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import blackboard_key, input_port
from ..status import COMPLETED, RUNNING, SKIPPED


class _EntryUpdated(Decorator):
    if_not_updated = SKIPPED
    ports = (input_port("entry", str, description="the blackboard entry to watch"),)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._seq = 0
        self._child_running = False

    def compile(self, tree) -> None:
        super().compile(tree)
        raw = self.raw_port("entry") or ""
        self._key = blackboard_key(raw, "entry") or raw

    def tick(self) -> int:
        self._child_status = -1
        if not self._child_running:
            current = self.blackboard.sequence_id(self._key)
            previous, self._seq = self._seq, current if current is not None else self._seq
            if current is None or previous == current:
                s = self.if_not_updated
                if s != SKIPPED:
                    self.status = s
                return s
        s = self._child_tick()
        self._child_status = s
        self._child_running = s == RUNNING
        if s in COMPLETED:
            self.reset_child()
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        self._child_running = False
        super().halt()


class SkipUnlessUpdated(_EntryUpdated):
    type_id = "SkipUnlessUpdated"
    if_not_updated = SKIPPED


class WaitValueUpdate(_EntryUpdated):
    type_id = "WaitValueUpdate"
    if_not_updated = RUNNING
