"""Errors of the BT runtime and its XML loader; loader errors carry file and line."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a tree file: where and what."""

    file: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.message}"


class BTError(Exception):
    """Base of every behavior-tree error."""


class TreeFileError(BTError):
    """A tree file (or text) is wrong; ``problems`` lists every error found, each with file and line."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class TickError(BTError):
    """A node broke the rules while ticking (a Condition returned RUNNING, a leaf returned no status...)."""


class PortError(BTError):
    """A port was read or written wrongly: undeclared, unmapped, missing on the blackboard, wrong type."""
