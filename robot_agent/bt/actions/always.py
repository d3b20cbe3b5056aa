"""AlwaysSuccess and AlwaysFailure: their parent calls a bare function, no node method."""

from __future__ import annotations

from ..leaves import Action
from ..status import FAILURE, SUCCESS


def _success() -> int:
    return SUCCESS


def _failure() -> int:
    return FAILURE


class AlwaysSuccess(Action):
    type_id = "AlwaysSuccess"

    def tick(self) -> int:
        return SUCCESS

    def tick_callable(self):
        return _success


class AlwaysFailure(Action):
    type_id = "AlwaysFailure"

    def tick(self) -> int:
        return FAILURE

    def tick_callable(self):
        return _failure
