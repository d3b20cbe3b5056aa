"""AlwaysSuccess and AlwaysFailure: their parent calls a bare function, no node method."""

from __future__ import annotations

from ..leaves import Action
from ..status import FAILURE, SUCCESS


def _success() -> int:
    return SUCCESS


def _failure() -> int:
    return FAILURE


class _Constant(Action):
    """Returns ``fn()`` every tick; the parent's hot loop calls ``fn`` itself."""

    fn = staticmethod(_success)

    def tick(self) -> int:
        return self.fn()

    def tick_callable(self):
        return self.fn


class AlwaysSuccess(_Constant):
    type_id = "AlwaysSuccess"
    fn = staticmethod(_success)


class AlwaysFailure(_Constant):
    type_id = "AlwaysFailure"
    fn = staticmethod(_failure)
