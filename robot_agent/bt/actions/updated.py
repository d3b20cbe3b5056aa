"""WasEntryUpdated entry: SUCCESS when the blackboard entry was written since the node last looked."""

from __future__ import annotations

from ..leaves import Action
from ..ports import WatchesEntry
from ..status import FAILURE, SUCCESS


class WasEntryUpdated(WatchesEntry, Action):
    type_id = "WasEntryUpdated"

    def tick(self) -> int:
        return SUCCESS if self.entry_updated() else FAILURE
