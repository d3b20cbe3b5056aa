"""Switch2 ... Switch6: tick the child whose ``case_N`` equals ``variable``, else the last (default) child.

Cases compare as BehaviorTree.CPP's ``CheckStringEquality``: equal text, or both read as the same number
(enum names included). A RUNNING child is halted when another case matches on a later tick.
"""

from __future__ import annotations

import re

from ..ports import input_port
from ..status import RUNNING, SKIPPED
from ._common import Recording

_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def same_case(variable: str, value: str, enums: dict[str, int]) -> bool:
    """BehaviorTree.CPP's ``details::CheckStringEquality``: equal text, else equal numbers (the whole text
    must be the number: ``"5 "`` is not 5), enum names read as their values."""
    if variable == value:
        return True

    def number(text: str) -> float | None:
        if text in enums:
            return float(enums[text])
        return float(text) if _NUMBER.fullmatch(text) else None

    a, b = number(variable), number(value)
    return a is not None and b is not None and abs(a - b) <= 1.1920928955078125e-07


class _Switch(Recording):
    reads_own_status = False
    cases = 0

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._running = -1

    def tick(self) -> int:
        self._seen = {}
        match = self.cases
        variable = self.get_input("variable", None)
        if variable is not None:
            variable = str(variable) if not isinstance(variable, float) else f"{variable:g}"
            enums = self.tree.enums if self.tree is not None else {}
            for i in range(self.cases):
                value = self.get_input(f"case_{i + 1}", None)
                if value is not None and same_case(variable, str(value), enums):
                    match = i
                    break
        if self._running != -1 and self._running != match:
            self.halt_child(self._running)
        s = self.tick_child(match)
        if s == SKIPPED:
            self._running = -1
            return SKIPPED
        if s == RUNNING:
            self._running = match
        else:
            self.reset_children()
            self._running = -1
        self.status = s
        return s

    def halt(self) -> None:
        self._running = -1
        super().halt()


def _switch(n: int) -> type[_Switch]:
    ports = (input_port("variable", str), *(input_port(f"case_{i + 1}", str) for i in range(n)))
    attrs = {"type_id": f"Switch{n}", "cases": n, "arity": (n + 1, n + 1), "ports": ports}
    return type(f"Switch{n}", (_Switch,), attrs)


Switch2, Switch3, Switch4, Switch5, Switch6 = (_switch(n) for n in range(2, 7))
