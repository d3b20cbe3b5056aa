"""WasEntryUpdated entry: SUCCESS when the blackboard entry was written since the node last looked."""

from __future__ import annotations

from ..leaves import Action
from ..ports import blackboard_key, input_port
from ..status import FAILURE, SUCCESS


class WasEntryUpdated(Action):
    type_id = "WasEntryUpdated"
    ports = (input_port("entry", str, description="the blackboard entry to watch"),)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._seq = 0

    def compile(self, tree) -> None:
        super().compile(tree)
        raw = self.raw_port("entry") or ""
        self._key = blackboard_key(raw, "entry") or raw

    def tick(self) -> int:
        current = self.blackboard.sequence_id(self._key)
        if current is None:
            return FAILURE
        previous, self._seq = self._seq, current
        return SUCCESS if previous != current else FAILURE
