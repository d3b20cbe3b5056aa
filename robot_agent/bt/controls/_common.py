"""The tick loops of the Sequence and Fallback families, the snapshot rule and the bad-status error.

A ``Chain`` ticks its children left to right and stops at the first one whose status is not ``passing``
(SUCCESS for the Sequence family, FAILURE for the Fallback family). The loop is written once, in
``chain_ticks``, and each family gets its copy with ``passing`` and ``deciding`` bound as closure
constants (as fast to read as a literal, unlike an attribute). What a RUNNING or deciding child leaves
behind is set by class attributes:

* ``reactive``: every tick starts at the first child, and a child left RUNNING by an earlier tick is
  halted when an earlier child now decides (ReactiveSequence, ReactiveFallback);
* otherwise the next tick resumes the RUNNING child (Sequence, Fallback), and with ``keep_index`` a
  deciding child is where the next tick starts, so finished children are not redone (SequenceWithMemory).
"""

from __future__ import annotations

from collections.abc import Callable

from ..errors import TickError
from ..node import Control
from ..status import FAILURE, NAMES, RUNNING, SUCCESS


def bad_status(parent, index: int, value) -> TickError:
    """The error for a child that returned something other than RUNNING, SUCCESS or FAILURE."""
    child = parent.children[index]
    shown = NAMES[value] if type(value) is int and 0 <= value < len(NAMES) else repr(value)
    return TickError(
        f"{child.name!r} ({child.type_id}) returned {shown}; a node must return RUNNING, SUCCESS or FAILURE"
    )


def chain_ticks(passing: int, deciding: int) -> tuple[Callable, Callable]:
    """The memory and the reactive tick of a chain whose children move on with ``passing``."""

    def tick(self) -> int:
        """Resume where the last tick stopped (a RUNNING child, or the deciding one with ``keep_index``)."""
        start = self._idx
        for k, t in enumerate(self._ticks if start == 0 else self._ticks[start:], start):  # noqa: B007
            s = t()
            if s != passing:
                break
        else:
            self._first = start
            self._last = self._n - 1
            self._idx = 0
            self._run = -1
            return passing
        self._first = start
        self._last = k
        if s == RUNNING and s is not True:
            self._idx = self._run = k
            return RUNNING
        if s == deciding:
            self._idx = k if self._keep else 0
            self._run = -1
            return s
        raise bad_status(self, k, s)

    def tick_reactive(self) -> int:
        """Start at the first child; halt a child left RUNNING that an earlier child now overrides."""
        for k, t in enumerate(self._ticks):  # noqa: B007 (k names the child that stopped the loop)
            s = t()
            if s != passing:
                break
        else:
            self._last = self._n - 1
            self._run = -1
            return passing
        self._last = k
        prev = self._run
        if s == RUNNING and s is not True:
            if prev > k:
                self.children[prev].halt()
            self._run = k
            return RUNNING
        if s == deciding:
            if prev > k:
                self.children[prev].halt()
            self._run = -1
            return s
        raise bad_status(self, k, s)

    return tick, tick_reactive


class Chain(Control):
    """Ticks children left to right until one is not ``passing``; records the range it ticked.

    It records the range of children it ticked (``_first``..``_last``): all but the last returned
    ``passing`` and the last returned what the composite itself returned, which is all a snapshot needs.
    """

    #: The child status that moves on to the next child; the other finished status decides.
    passing = SUCCESS
    deciding = FAILURE
    reactive = False
    keep_index = False
    _tick_memory, _tick_reactive = chain_ticks(SUCCESS, FAILURE)

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        cls._tick_memory, cls._tick_reactive = chain_ticks(cls.passing, cls.deciding)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._keep = self.keep_index
        self._idx = 0  # where the next tick starts (always 0 when reactive)
        self._run = -1  # the child left RUNNING, if any

    def fast_tick(self):
        return self._tick_reactive if self.reactive else self._tick_memory

    def tick(self) -> int:
        return self._tick_reactive() if self.reactive else self._tick_memory()

    def halt(self) -> None:
        if self._run >= 0:
            self.children[self._run].halt()
            self._run = -1
        if not self._keep:
            self._idx = 0

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        kids = self.children
        passing = self.passing
        first, last = self._first, self._last
        for k in range(first, last):
            kids[k].collect(passing, out)
        if last >= first:
            kids[last].collect(status, out)
