"""SkipUnlessUpdated and WaitValueUpdate: tick the child only when the blackboard ``entry`` was written
since the node last looked (each write bumps the entry's sequence number, as in BehaviorTree.CPP);
otherwise SKIPPED (SkipUnlessUpdated) or RUNNING (WaitValueUpdate). A child that runs is ticked until it
finishes, whatever the entry does.
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import WatchesEntry
from ..status import RUNNING, SKIPPED


class _EntryUpdated(WatchesEntry, Decorator):
    if_not_updated = SKIPPED

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._child_running = False

    def tick(self) -> int:
        self._child_status = -1
        if not self._child_running and not self.entry_updated():
            s = self.if_not_updated
            if s != SKIPPED:
                self.status = s
            return s
        s = self.relay()
        self._child_running = s == RUNNING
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
