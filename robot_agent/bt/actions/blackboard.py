"""SetBlackboard and UnsetBlackboard.

``SetBlackboard value output_key``: write ``value`` (a literal, or the entry a ``{key}`` names) to the
entry ``output_key``; a string written to an entry holding a number is converted to that type, as
BehaviorTree.CPP parses it with the entry's type. ``UnsetBlackboard key``: remove the entry.
"""

from __future__ import annotations

from ..errors import PortError, TickError
from ..leaves import Action
from ..ports import blackboard_key, inout_port, input_port
from ..status import FAILURE, SUCCESS


class SetBlackboard(Action):
    type_id = "SetBlackboard"
    ports = (
        input_port("value", str, description="the value to write into output_key"),
        inout_port("output_key", str, description="the blackboard entry to write"),
    )

    def tick(self) -> int:
        out = self.get_input("output_key")
        bb = self.blackboard
        raw = self.raw_port("value") or ""
        src = blackboard_key(raw, "value")
        if src is not None:
            if src not in bb:
                raise PortError(f"{self.name}: the entry {{{src}}} that [value] refers to does not exist")
            value = bb.get(src)
        else:
            value = raw
        if value is None:
            return FAILURE
        if isinstance(value, str) and out in bb:
            old = bb.get(out)
            if not isinstance(old, str) and old is not None:
                value = _parse_like(value, old, out)
        bb.set(out, value)
        return SUCCESS


def _parse_like(text: str, old, key: str):
    try:
        if isinstance(old, bool):
            low = text.strip().lower()
            if low not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return low in ("true", "1")
        if isinstance(old, int):
            return int(text)
        if isinstance(old, float):
            return float(text)
    except ValueError:
        raise TickError(f"cannot convert {text!r} to {type(old).__name__} for the entry [{key}]") from None
    return text


class UnsetBlackboard(Action):
    type_id = "UnsetBlackboard"
    ports = (input_port("key", str, description="the entry to remove"),)

    def tick(self) -> int:
        self.blackboard.unset(self.get_input("key"))
        return SUCCESS
