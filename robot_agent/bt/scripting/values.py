"""Value rules of BehaviorTree.CPP 4's scripts (``scripting/operators.hpp`` and ``safe_any.hpp``).

Numbers are Python ``int`` (BehaviorTree.CPP's int64: integer literals, integer entries) or ``float``
(double: every arithmetic result, ``true``/``false``, enum names); strings are ``str``. What converts to
what, and what is an error, follows BehaviorTree.CPP: a string compared with a number is read as a
number (``"true"``, ``"false"``, an enum name, or digits), an integer converts to a bool only from 0 or 1,
a double to an integer only when nothing is truncated, and numbers are equal within float's epsilon.
"""

from __future__ import annotations

from typing import Any

from ..errors import TickError

#: std::numeric_limits<float>::epsilon(): how close two doubles must be to be equal in a script.
EPS = 1.1920928955078125e-07


class ScriptError(TickError):
    """A script failed while running (unknown entry, operands that do not mix, ...)."""


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, str)


def to_text(v: Any) -> str:
    """A value as BehaviorTree.CPP's ``Any::cast<std::string>`` writes it (doubles with six decimals)."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return f"{v:f}"
    return str(v)


def text_to_number(text: str, enums: dict[str, int] | None) -> float:
    """``StringToDouble``: ``true``/``false``, an enum name, or the number the text spells."""
    if text == "true":
        return 1.0
    if text == "false":
        return 0.0
    if enums and text in enums:
        return float(enums[text])
    try:
        return float(text)
    except ValueError:
        raise ScriptError(f"cannot convert {text!r} to a number") from None


def to_bool(v: Any) -> bool:
    """``Any::cast<bool>``: a double is true when non-zero, an integer must be 0 or 1, text true/false/1/0."""
    if isinstance(v, bool):
        return v
    if isinstance(v, float):
        return v != 0.0
    if isinstance(v, int):
        if v in (0, 1):
            return v == 1
        raise ScriptError(f"the integer {v} is not a boolean (0 or 1)")
    if isinstance(v, str):
        low = v.strip().lower()
        if low in ("true", "1"):
            return True
        if low in ("false", "0"):
            return False
        raise ScriptError(f"{v!r} is not a boolean")
    raise ScriptError(f"{v!r} is not a boolean")


def to_int(v: Any) -> int:
    """``Any::cast<int64_t>``: a double only when it has no fraction."""
    if isinstance(v, float):
        if not v.is_integer():
            raise ScriptError(f"{v} would be truncated to an integer")
        return int(v)
    if isinstance(v, int):
        return int(v)
    if isinstance(v, str):
        try:
            return int(v)
        except ValueError:
            raise ScriptError(f"{v!r} is not an integer") from None
    raise ScriptError(f"{v!r} is not an integer")


def same(a: float, b: float) -> bool:
    return abs(a - b) <= EPS


def copy_into(value: Any, old: Any) -> Any:
    """``Any::copyInto``: ``value`` stored in an entry that holds ``old`` (its type wins)."""
    if old is None:
        return value
    if isinstance(value, str) and isinstance(old, str):
        return value
    if type(value) is type(old):
        return value
    if is_number(value) and is_number(old):
        if isinstance(old, bool):
            return to_bool(value)
        if isinstance(old, int):
            return to_int(value)
        return float(value)
    raise ScriptError(f"a {type(value).__name__} cannot be stored in an entry holding a {type(old).__name__}")
