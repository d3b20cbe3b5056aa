"""BehaviorTree.CPP 4's script language: ``Script``, ``ScriptCondition``, ``Precondition`` and the
pre/post-condition attributes (``_skipIf``, ``_successIf``, ``_failureIf``, ``_while``, ``_onSuccess``,
``_onFailure``, ``_onHalted``, ``_post``).

``parse_script(text)`` returns a ``Script`` (raises ``ScriptSyntaxError`` for text that does not parse);
``script(env)`` runs it against an ``Environment`` (a blackboard scope and the registry's enums) and
returns the last statement's value, raising ``ScriptError`` for what BehaviorTree.CPP refuses at run time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .parser import ScriptSyntaxError, compile_script
from .values import ScriptError, to_bool, to_text


@dataclass
class Environment:
    """What a script sees: a blackboard scope (remapping applies) and the enums (name -> int)."""

    blackboard: Any
    enums: dict[str, int] = field(default_factory=dict)


class Script:
    """A parsed script: call it with an ``Environment``."""

    __slots__ = ("_exprs", "text")

    def __init__(self, text: str) -> None:
        self.text = text
        self._exprs = compile_script(text)

    def __call__(self, env: Environment) -> Any:
        result = None
        try:
            for expr in self._exprs:
                result = expr(env)
        except ScriptError as exc:
            raise ScriptError(f"error in script [{self.text}]: {exc}") from None
        return result

    def check(self, env: Environment) -> bool:
        """The script's value as a condition (``cast<bool>``)."""
        value = self(env)
        try:
            return to_bool(value)
        except ScriptError as exc:
            raise ScriptError(f"error in script [{self.text}]: {exc}") from None


def parse_script(text: str) -> Script:
    return Script(text)


def validate_script(text: str) -> str | None:
    """``None`` when ``text`` parses, else the reason."""
    try:
        Script(text)
    except ScriptSyntaxError as exc:
        return str(exc)
    return None


__all__ = [
    "Environment",
    "Script",
    "ScriptError",
    "ScriptSyntaxError",
    "parse_script",
    "to_bool",
    "to_text",
    "validate_script",
]
