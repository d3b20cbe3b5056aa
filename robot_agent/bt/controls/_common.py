"""The tick loops of the Sequence and Fallback families, and the record composites keep for snapshots.

A ``Chain`` ticks its children left to right and stops at the first one whose status is neither
``passing`` (SUCCESS for the Sequence family, FAILURE for the Fallback family) nor SKIPPED. The loops are
written once, in ``chain_ticks``, and each family gets its copy with ``passing`` and ``deciding`` bound as
closure constants (as fast to read as a literal, unlike an attribute). There are three forms, chosen by
class attributes, each BehaviorTree.CPP 4's:

* memory (``Sequence``, ``Fallback``): the next tick resumes the RUNNING child; a deciding child resets
  every child, and with ``keep_index`` (``SequenceWithMemory``) it is where the next tick starts;
* ``reactive`` (``ReactiveSequence``, ``ReactiveFallback``): every tick starts at the first child, and a
  RUNNING child halts every other one;
* ``interruptible`` (``AsyncSequence``, ``AsyncFallback``, and ``SequenceWithMemory``, which BehaviorTree.CPP
  makes interruptible whenever the tree has a wake-up signal, that is always): after a child that passes
  on its first tick the node returns RUNNING and asks the tree to tick again at once, so a parent (a
  Parallel, a reactive node) gets its turn between two children.

All children skipped: the node returns SKIPPED (and, as in BehaviorTree.CPP, keeps its stored RUNNING).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from ..node import Control, bad_status
from ..status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS


def chain_ticks(passing: int, deciding: int) -> tuple[Callable, Callable, Callable]:
    """The memory, reactive and interruptible ticks of a chain whose children move on with ``passing``.

    Long on purpose: it holds the three loops (each well under 80 lines), so that every family gets its
    own copies with ``passing`` and ``deciding`` bound as closure constants.

    The node's status is stored where it returns (RUNNING for SKIPPED too: BehaviorTree.CPP sets RUNNING
    when the tick starts and does not store SKIPPED); nothing reads it during the tick.
    """

    def tick(self) -> int:
        """Resume where the last tick stopped (a RUNNING child, or the deciding one with ``keep_index``)."""
        if self._skipped and self.status == IDLE:
            self._skipped = 0
        start = self._idx
        for k, t in enumerate(self._ticks if start == 0 else self._ticks[start:], start):
            s = t()
            if s != passing:
                if s == SKIPPED:
                    self._skip(k)
                    continue
                break
        else:
            self._first = start
            self._last = self._n - 1
            return self._passed(passing)
        self._first = start
        self._last = k
        if s == RUNNING and s is not True:
            self._idx = k
            self.status = RUNNING
            return RUNNING
        if s == deciding:
            return self._decide(k, s)
        raise bad_status(self.children[k], s)

    def tick_reactive(self) -> int:
        """Start at the first child; a RUNNING child halts every other child.

        Only the children after the one that stopped the loop can be RUNNING (the others returned this
        tick, and a skipped one is halted at once), so only those are checked; the others whose stored
        status matters are set back to IDLE. A skipped child leaves this loop for ``after_skip``.
        """
        for t in self._ticks:
            s = t()
            if s != passing:
                break
        else:
            self._stop = t
            if self._reset_idle:
                for c in self._reset_idle:
                    c.status = IDLE
            self.status = passing
            return passing
        self._stop = t
        if s == SKIPPED:
            return after_skip(self, t)
        return stopped(self, t, s)

    def stopped(self, t, s) -> int:
        """A reactive tick stopped at the child whose callable is ``t``: RUNNING or ``deciding`` resets the
        children that need it (``compile``); anything else is not a status."""
        if s == deciding:
            resets = self._on_deciding[t]
        elif s == RUNNING and s is not True:
            resets = self._on_running[t]
        else:
            raise bad_status(self.children[self._ticks.index(t)], s)
        self.status = s
        for c in resets:
            if c.status == RUNNING:
                c.halt_node()
            c.status = IDLE
        return s

    def after_skip(self, t) -> int:
        """The rest of a reactive tick once a child was skipped: halt it, go on with the next children."""
        ticks = self._ticks
        first = ticks.index(t)
        skipped = 0
        for k in range(first, self._n):
            s = SKIPPED if k == first else ticks[k]()
            self._stop = ticks[k]
            if s == SKIPPED:
                skipped += 1
                self._skip(k)
                self.halt_child(k)  # so that it can be skipped again
            elif s != passing:
                return stopped(self, ticks[k], s)
        for c in self._reset_idle:
            c.status = IDLE
        if first == 0 and skipped == self._n:
            self.status = RUNNING
            return SKIPPED
        self.status = passing
        return passing

    def tick_interruptible(self) -> int:
        """Like ``tick``, but return RUNNING (and wake the tree) after a child that passed at its first tick."""
        if self.status == IDLE:
            self._skipped = 0
        self.status = RUNNING
        self._tail = -1
        kids, ticks, n = self.children, self._ticks, self._n
        k = self._first = self._idx
        while k < n:
            prev = kids[k].status
            s = ticks[k]()
            if s == passing:
                k += 1
                if prev == IDLE and k < n and self.tree.wake_enabled:
                    self._idx = k
                    self._last = k - 1
                    self._tail = passing
                    self.wake_up()
                    return RUNNING
            elif s == SKIPPED:
                self._skip(k)
                k += 1
            elif s == RUNNING and s is not True:
                self._idx = self._last = k
                return RUNNING
            elif s == deciding:
                self._last = k
                return self._decide(k, s)
            else:
                raise bad_status(kids[k], s)
        self._last = n - 1
        return self._passed(passing)

    return tick, tick_reactive, tick_interruptible


class Chain(Control):
    """Ticks children left to right until one is not ``passing``; records the range it ticked.

    It records the range of children it ticked (``_first``..``_last``) and the ones that were skipped: the
    others before the last returned ``passing`` and the last returned what the composite returned (or
    ``_tail``), which is all a snapshot needs.
    """

    #: The child status that moves on to the next child; the other finished status decides.
    passing = SUCCESS
    deciding = FAILURE
    reactive = False
    interruptible = False
    keep_index = False
    _tail = -1  # the interruptible form: what the last child ticked returned, when it is not the node's
    _tick_memory, _tick_reactive, _tick_interruptible = chain_ticks(SUCCESS, FAILURE)

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        cls._tick_memory, cls._tick_reactive, cls._tick_interruptible = chain_ticks(cls.passing, cls.deciding)
        cls.reads_child_status = cls.interruptible
        cls.reads_own_status = not cls.reactive  # the memory forms reset their skip count when IDLE

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._idx = 0  # where the next tick starts (always 0 when reactive)
        self._skipped = 0  # children skipped since the node started (BehaviorTree.CPP's skipped_count_)
        self._skips: tuple[int, list[int]] | None = None  # (tree pass, children skipped then), for snapshots

    def compile(self, tree) -> None:
        super().compile(tree)
        if self.reactive:
            # the reactive loop finds a child's position with index(): make every callable distinct
            # (AlwaysSuccess children share one function, and so do leaves registered with one function)
            seen: set[int] = set()
            ticks = []
            for t in self._ticks:
                ticks.append(partial(t) if id(t) in seen else t)
                seen.add(id(ticks[-1]))
            self._ticks = tuple(ticks)
            # which children to reset when child k runs or decides: the ones after k may be RUNNING (halt
            # them), the ones before it returned this tick (set back to IDLE if their status matters)
            kids, stateful, idle = self.children, set(map(id, self._stateful)), set(map(id, self._reset_idle))
            n = len(kids)
            above = [tuple(c for c in kids[k + 1 :] if id(c) in stateful) for k in range(n)]
            # keyed by the child's callable: the loop knows which callable stopped it, not its index
            self._on_running = {
                self._ticks[k]: tuple(c for c in kids[:k] if id(c) in idle) + above[k] for k in range(n)
            }
            self._on_deciding = {
                self._ticks[k]: tuple(c for c in kids[: k + 1] if id(c) in idle) + above[k] for k in range(n)
            }
            self._stop = self._ticks[-1]

    def tick_callable(self):
        if self.reactive:
            return self._tick_reactive
        return self._tick_interruptible if self.interruptible else self._tick_memory

    def tick(self) -> int:
        return self.tick_callable()()

    def _skip(self, k: int) -> None:
        """Count a skipped child, and remember it (with the tree's pass number) for the snapshot."""
        self._skipped += 1
        stamp = self.tree.pass_stamp() if self.tree is not None else None
        if self._skips is None or self._skips[0] != stamp:
            self._skips = (stamp, [])
        self._skips[1].append(k)

    def _passed(self, passing: int) -> int:
        """The end of a tick in which every child passed or was skipped: reset them, start at the first next."""
        if self._stateful:
            self.reset_children()
        self._idx = 0
        if self._skipped:
            return self._all_skipped(passing)
        self.status = passing
        return passing

    def _all_skipped(self, passing: int) -> int:
        """The end of a tick in which some children were skipped: SKIPPED when all of them were."""
        all_skipped = self._skipped == self._n
        self._skipped = 0
        self.status = RUNNING if all_skipped else passing
        return SKIPPED if all_skipped else passing

    def _decide(self, k: int, s: int) -> int:
        if self.keep_index:
            self._idx = k
            for i in range(k, self._n):
                self.halt_child(i)
        else:
            self.reset_children()
            self._idx = 0
        self.status = s
        return s

    def halt(self) -> None:
        if not self.keep_index:
            self._idx = 0
        self._skipped = 0
        super().halt()

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        kids, passing = self.children, self.passing
        if self.reactive:
            first, last = 0, self._ticks.index(self._stop)
        else:
            first, last = self._first, self._last
        recorded = self._skips
        if recorded is not None and self.tree is not None and recorded[0] == self.tree.collect_stamp:
            skips = recorded[1]
            for k in range(first, last + 1):
                tail = self._tail if self._tail >= 0 else status
                kids[k].collect(SKIPPED if k in skips else passing if k < last else tail, out)
            return
        for k in range(first, last):
            kids[k].collect(passing, out)
        if last >= first:
            kids[last].collect(self._tail if self._tail >= 0 else status, out)


class Recording(Control):
    """A composite that records each child it ticks this tick (``tick_child``), for the snapshot."""

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._seen: dict[int, int] = {}

    def tick_child(self, index: int) -> int:
        s = self._ticks[index]()
        self._seen[index] = s
        return s

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        for i, s in self._seen.items():
            self.children[i].collect(s, out)
