"""Declared ports of a node, as BehaviorTree.CPP's ``providedPorts()``: name, direction, type, default.

A port's value in XML is either a blackboard reference ``{key}`` (``{=}`` means the key named like the
port, ``@key`` the root blackboard's key) or a literal string converted to the port's type when the tree is
built, so a bad literal is a load error with file and line, not a surprise at tick time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

INPUT, OUTPUT, INOUT = "input", "output", "inout"
_NO_DEFAULT = object()


def _to_bool(text: str) -> bool:
    low = text.strip().lower()
    if low in ("true", "1", "yes"):
        return True
    if low in ("false", "0", "no"):
        return False
    raise ValueError(f"{text!r} is not a boolean (true/false)")


#: How a literal becomes a value of the port's type, and the type's name in BehaviorTree.CPP's model.
CONVERTERS: dict[Any, Callable[[str], Any]] = {str: str, int: int, float: float, bool: _to_bool, None: str}
CPP_TYPE_NAMES = {str: "std::string", int: "int", float: "double", bool: "bool"}
_FROM_CPP = {
    "std::string": str,
    "string": str,
    "int": int,
    "long": int,
    "unsigned": int,
    "unsigned int": int,
    "double": float,
    "float": float,
    "bool": bool,
}


def type_from_cpp(name: str | None) -> Any:
    """The Python type for a ``type=`` attribute of ``<TreeNodesModel>``; unknown C++ types stay strings."""
    return _FROM_CPP.get((name or "").strip())


@dataclass(frozen=True)
class Port:
    """One declared port. ``default`` is the XML string form (``None``: the port is mandatory)."""

    name: str
    direction: str = INPUT
    type: Any = None
    default: str | None = None
    description: str = ""
    cpp_type: str | None = None

    @property
    def mandatory(self) -> bool:
        return self.default is None

    def convert(self, text: str) -> Any:
        """A literal string as a value of this port's type; raises ``ValueError`` saying why not."""
        conv = CONVERTERS.get(self.type, self.type)
        try:
            return conv(text)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"port {self.name!r}: {text!r} is not a {self.type_name}: {exc}") from None

    @property
    def type_name(self) -> str:
        if self.cpp_type:
            return self.cpp_type
        if self.type in CPP_TYPE_NAMES:
            return CPP_TYPE_NAMES[self.type]
        return getattr(self.type, "cpp_type", None) or getattr(self.type, "__name__", "std::string")


def _make(direction: str):
    def make(name: str, type: Any = str, default: Any = _NO_DEFAULT, description: str = "") -> Port:
        text = None if default is _NO_DEFAULT else _default_text(default)
        return Port(name, direction, type, text, description)

    make.__name__ = f"{direction}_port"
    make.__doc__ = f"Declare an {direction} port (``default`` may be a value, a literal string or ``'{{key}}'``)."
    return make


def _default_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


input_port = _make(INPUT)
output_port = _make(OUTPUT)
inout_port = _make(INOUT)


def blackboard_key(text: str, port_name: str) -> str | None:
    """The key of a ``{key}`` reference (``{=}`` is the port's own name), or ``None`` for a literal."""
    text = text.strip()
    if len(text) >= 3 and text[0] == "{" and text[-1] == "}":
        key = text[1:-1].strip()
        return port_name if key == "=" else key
    return None


class WatchesEntry:
    """A node mixin: the blackboard entry its ``entry`` port names, and whether it was written since the node
    last looked (each write bumps the entry's sequence number, as in BehaviorTree.CPP)."""

    ports = (input_port("entry", str, description="the blackboard entry to watch"),)
    _seq = 0

    def compile(self, tree) -> None:
        super().compile(tree)
        raw = self.raw_port("entry") or ""
        self._key = blackboard_key(raw, "entry") or raw

    def entry_updated(self) -> bool:
        """Written since the last look (False too when there is no such entry)."""
        current = self.blackboard.sequence_id(self._key)
        if current is None:
            return False
        previous, self._seq = self._seq, current
        return previous != current
