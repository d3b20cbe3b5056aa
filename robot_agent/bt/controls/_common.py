"""What the Sequence and Fallback families share: the snapshot rule and the bad-status error."""

from __future__ import annotations

from ..errors import TickError
from ..node import Control
from ..status import NAMES


def bad_status(parent, index: int, value) -> TickError:
    """The error for a child that returned something other than RUNNING, SUCCESS or FAILURE."""
    child = parent.children[index]
    shown = NAMES[value] if type(value) is int and 0 <= value < 4 else repr(value)
    return TickError(
        f"{child.name!r} ({child.type_id}) returned {shown}; a node must return RUNNING, SUCCESS or FAILURE"
    )


class Chain(Control):
    """A composite that ticks children left to right and stops at the first one that is not ``passing``.

    It records the range of children it ticked (``_first``..``_last``): all but the last returned
    ``passing`` and the last returned what the composite itself returned, which is all a snapshot needs.
    """

    passing = 2

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        kids = self.children
        passing = self.passing
        first, last = self._first, self._last
        for k in range(first, last):
            kids[k].collect(passing, out)
        if last >= first:
            kids[last].collect(status, out)
