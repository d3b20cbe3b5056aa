"""A runnable tree: the root's only child, its node ids, clock, blackboard, tick loop and observers.

Node ids are the depth-first order of the nodes (``protocol``'s ``BtNode.id``). ``tick()`` is the hot
path: one call into the compiled root, a counter, and one check for observers. It is BehaviorTree.CPP's
``tickOnce()``: while the root is RUNNING and a node asked for a wake-up (an interruptible Repeat,
Retry or async sequence between two cycles), the root is ticked again at once; unlike BehaviorTree.CPP,
at most ``max_wakeups`` times, so a tick always returns. The per-tick snapshot
(which nodes the tick reached, with what status) is rebuilt only when someone asks for it, so a tree
with no observer pays nothing for them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator

from .blackboard import Blackboard
from .clock import ManualClock
from .errors import TickError
from .leaves import TwinGroup, TwinLeaf
from .node import Node
from .status import FAILURE, IDLE, NAMES, RUNNING, SKIPPED, SUCCESS

#: ``observer(tree, changes)``: called after every tick; ``changes`` lists (node id, status) pairs whose
#: status differs from the previous tick's snapshot (un-reached nodes count as IDLE).
Observer = Callable[["Tree", list[tuple[int, int]]], None]


class Tree:
    """The root (``∅``) of a behavior tree: ticks its only child when told to, or every ``interval`` s."""

    def __init__(
        self,
        root: Node,
        *,
        clock: Callable[[], float] | None = None,
        interval: float = 0.1,
        blackboard: Blackboard | None = None,
        name: str = "MainTree",
        enums: dict[str, int] | None = None,
        max_wakeups: int = 1000,
        wake_up: bool = True,
    ) -> None:
        self.root = root
        #: Nodes may ask for a wake-up (BehaviorTree.CPP's ``requiresWakeUp()``: true in every tree its
        #: factory builds, false for nodes assembled by hand, which BehaviorTree.CPP's fixtures test).
        self.wake_enabled = wake_up
        #: The wake-up signal every node shares (a one-item list: the cheapest mutable cell to test).
        self.wake: list[bool] = [False]
        self.enums: dict[str, int] = dict(enums or {})
        self.max_wakeups = max_wakeups
        #: Ticks that ended because ``max_wakeups`` re-ticks were not enough (BehaviorTree.CPP spins on).
        self.wakeup_limit_hits = 0
        self.name = name
        self.clock = clock if clock is not None else ManualClock()
        self.interval = interval
        self.blackboard = blackboard if blackboard is not None else Blackboard()
        self.nodes: list[Node] = list(root.walk())
        self.twin_groups: list[TwinGroup] = []
        seen_groups: set[int] = set()
        for i, node in enumerate(self.nodes):
            node.id = i
            node.tree = None
            if node.blackboard is None:
                node.blackboard = self.blackboard
            if isinstance(node, TwinLeaf) and id(node.group) not in seen_groups:
                seen_groups.add(id(node.group))
                self.twin_groups.append(node.group)
                if node.group.impl.blackboard is None:
                    node.group.impl.blackboard = node.blackboard
        self._labels = self._make_labels()
        self._by_label = {label: node for node, label in zip(self.nodes, self._labels, strict=True)}
        for node in reversed(self.nodes):  # children before parents: parents loop over compiled children
            node.compile(self)
        self._tick = root.fast_tick()
        self._root_keeps = root.stateful
        self._root_resets = root.stateful and root.status_matters
        self._observers: list[Observer] = []
        self._previous: dict[int, int] = {}
        self.last_snapshot: dict[int, int] = {}
        self.tick_count = 0
        #: Re-ticks after a wake-up so far; with ``tick_count`` it names the pass a node records things in.
        self.wake_passes = 0
        self.collect_stamp: tuple[int, int] = (-1, 0)
        self.status = IDLE
        self._next_due: float | None = None
        self._passes: tuple[int, dict[int, int]] | None = None

    # ---- labels --------------------------------------------------------------------------------------
    def _make_labels(self) -> list[str]:
        """A node's name when unique (twins of one group share theirs), else ``name#id``."""
        owners: dict[str, set] = {}
        for node in self.nodes:
            owners.setdefault(node.name, set()).add(id(node.group) if isinstance(node, TwinLeaf) else id(node))
        return [node.name if len(owners[node.name]) == 1 else f"{node.name}#{node.id}" for node in self.nodes]

    def label_of(self, node: Node) -> str:
        return self._labels[node.id]

    def find(self, label: str) -> list[Node]:
        """Nodes whose label or name is ``label`` (twins: every member)."""
        if label in self._by_label and not isinstance(self._by_label[label], TwinLeaf):
            return [self._by_label[label]]
        return [n for n in self.nodes if self._labels[n.id] == label or n.name == label]

    # ---- ticking -------------------------------------------------------------------------------------
    def tick(self) -> int:
        """Tick the root's child (BehaviorTree.CPP's ``tickOnce``); returns its status."""
        s = self._tick()
        if s == SUCCESS or s == FAILURE:  # noqa: SIM109 (the common case first, and no tuple to build)
            if self._root_resets:
                self.root.status = IDLE
        elif s == RUNNING and s is not True:
            if self.wake[0]:
                s = self._woken()
                if s != RUNNING and s != SKIPPED and self._root_resets:
                    self.root.status = IDLE
        elif s != SKIPPED:
            raise TickError(f"the root {self.root.name!r} returned {s!r}; a node must return a status")
        self.tick_count += 1
        self.status = s
        if self._observers:
            self._notify()
        return s

    def pass_stamp(self) -> tuple[int, int]:
        """During a tick, the name of the pass from the root being run (what ``collect_stamp`` matches)."""
        return (self.tick_count, self.wake_passes)

    def _woken(self) -> int:
        """Tick again while RUNNING and woken up (the signal is consumed each time it is looked at)."""
        wake, tick = self.wake, self._tick
        s = RUNNING
        passes: dict[int, int] = {}
        self._passes = (self.tick_count + 1, passes)  # what the earlier passes of this tick reached
        for _ in range(self.max_wakeups):
            if s != RUNNING or not wake[0]:
                return s
            wake[0] = False
            self.collect_stamp = (self.tick_count, self.wake_passes)
            self.root.collect(s, passes)
            self.wake_passes += 1
            s = tick()
        if s == RUNNING and wake[0]:
            self.wakeup_limit_hits += 1  # the signal stays set: the next tick goes on where this one stopped
        return s

    def tick_exactly_once(self) -> int:
        """One tick of the root, never again at once (BehaviorTree.CPP's ``tickExactlyOnce``)."""
        s = self._tick()
        if (s != SUCCESS and s != FAILURE and s != RUNNING and s != SKIPPED) or s is True:
            raise TickError(f"the root {self.root.name!r} returned {s!r}; a node must return a status")
        if s != RUNNING and s != SKIPPED and self._root_resets:
            self.root.status = IDLE
        self.tick_count += 1
        self.status = s
        if self._observers:
            self._notify()
        return s

    def execute_root(self) -> int:
        """One pass of the root as a parent would tick it (BehaviorTree.CPP's ``root.executeTick()``):
        no wake-up re-ticks and no reset of the root when it finishes."""
        s = self._tick()
        self.tick_count += 1
        self.status = s
        if self._observers:
            self._notify()
        return s

    def tick_if_due(self) -> int | None:
        """Tick when ``interval`` seconds of the clock have passed since the last tick (the seed's ΔT)."""
        now = self.clock()
        if self._next_due is not None and now < self._next_due:
            return None
        self._next_due = now + self.interval
        return self.tick()

    def tick_while_running(self, max_ticks: int = 1_000_000, advance: Callable[[], object] | None = None) -> int:
        """Tick until the root finishes (or ``max_ticks``); ``advance`` moves the clock between ticks."""
        s = self.tick()
        for _ in range(max_ticks - 1):
            if s != RUNNING:
                break
            if advance is not None:
                advance()
            s = self.tick()
        return s

    def halt(self) -> None:
        """Halt every RUNNING node; the next snapshot is all IDLE."""
        self.root.reset() if self._root_keeps else self.root.halt()
        self.status = IDLE
        if self._observers:
            self.last_snapshot = {}
            changes = [(i, IDLE) for i, s in sorted(self._previous.items()) if s != IDLE]
            self._previous = {}
            for obs in tuple(self._observers):
                obs(self, changes)

    # ---- snapshots and observers ---------------------------------------------------------------------
    def reached(self) -> dict[int, int]:
        """Node id -> status for the nodes the last tick reached (twins not counted twice)."""
        out: dict[int, int] = {}
        if self.tick_count:
            if self._passes is not None and self._passes[0] == self.tick_count:
                out.update(self._passes[1])
            self.collect_stamp = (self.tick_count - 1, self.wake_passes)
            self.root.collect(self.status, out)
        return out

    def snapshot(self) -> dict[int, int]:
        """Like ``reached()``, plus twins: a group one of whose members was reached shows on all of them."""
        out = self.reached()
        for group in self.twin_groups:
            ids = [m.id for m in group.members]
            if any(i in out for i in ids):
                for i in ids:
                    out[i] = group.status
        return out

    def statuses_by_label(self, snapshot: dict[int, int] | None = None) -> dict[str, str]:
        snap = self.snapshot() if snapshot is None else snapshot
        return {self._labels[i]: NAMES[s] for i, s in sorted(snap.items())}

    def add_observer(self, observer: Observer) -> Observer:
        self._observers.append(observer)
        return observer

    def remove_observer(self, observer: Observer) -> None:
        self._observers.remove(observer)

    def _notify(self) -> None:
        snap = self.snapshot()
        prev = self._previous
        changes = [(i, s) for i, s in snap.items() if prev.get(i, IDLE) != s]
        changes += [(i, IDLE) for i, s in prev.items() if s != IDLE and i not in snap]
        changes.sort()
        self._previous = snap
        self.last_snapshot = snap
        for obs in tuple(self._observers):
            obs(self, changes)

    # ---- introspection -------------------------------------------------------------------------------
    def __iter__(self) -> Iterator[Node]:
        return iter(self.nodes)

    def __len__(self) -> int:
        return len(self.nodes)

    def node_table(self) -> list[tuple[int, int, str, str]]:
        """(id, parent id or -1, type ID, name) for every node: the fields of ``protocol``'s ``BtNode``."""
        return [(n.id, n.parent.id if n.parent is not None else -1, n.type_id, n.name) for n in self.nodes]

    def counts(self) -> Counter:
        return Counter(n.type_id for n in self.nodes)
