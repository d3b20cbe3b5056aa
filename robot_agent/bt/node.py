"""The base of every node: identity, children, ports, status, halting and the hooks the tree compiles.

Ticking is plain method calls returning int statuses, with BehaviorTree.CPP 4's rules for what a node
remembers between ticks:

* ``status`` is BehaviorTree.CPP's stored status: RUNNING from the start of a composite's tick, then what
  the node returned (SKIPPED is not stored, so a skipped node stays as it was). A parent resets its
  children (``reset``: halt the RUNNING ones, then IDLE) when it finishes, as ``resetChildren`` does.
* Each node hands its parent the callable to put in its hot loop (``fast_tick``). A leaf whose status
  nobody reads (no scripts, nothing to halt, a parent that does not ask) hands over its bare tick and
  keeps no status, so a tick of a hundred function leaves costs a hundred calls and nothing more.
* Pre- and post-condition scripts (``_skipIf`` ... ``_post``) wrap the callable (``scripting.conditions``).
* A node asks the tree to tick again at once with ``wake_up()`` (BehaviorTree.CPP's ``emitWakeUpSignal``),
  which the interruptible nodes (Repeat, RetryUntilSuccessful, the async sequences) do between cycles.

A node does not store what it reached on every tick; the tree rebuilds a snapshot on demand from what
each composite records about how far it got (``collect``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from .blackboard import Blackboard
from .errors import PortError, TickError
from .ports import INPUT, OUTPUT, Port, blackboard_key
from .status import COMPLETED, IDLE, NAMES, RUNNING, SKIPPED

CONTROL, DECORATOR, ACTION, CONDITION, SUBTREE = "Control", "Decorator", "Action", "Condition", "SubTree"


def bad_status(node: Node, value) -> TickError:
    """The error for a node that returned something that is not a status."""
    shown = NAMES[value] if type(value) is int and 0 <= value < len(NAMES) else repr(value)
    return TickError(
        f"{node.name!r} ({node.type_id}) returned {shown}; a node must return RUNNING, SUCCESS, FAILURE or SKIPPED"
    )


class Node:
    """A node of a tree. Subclasses override ``tick`` (and ``halt`` when they keep state)."""

    #: Category as BehaviorTree.CPP's ``<TreeNodesModel>`` names it.
    kind: ClassVar[str] = ACTION
    #: Registration ID; the registry sets it on the instances it builds.
    type_id: ClassVar[str] = ""
    #: Declared ports (BehaviorTree.CPP's ``providedPorts()``).
    ports: ClassVar[tuple[Port, ...]] = ()
    #: How many children the node takes: (min, max), max ``None`` for any number.
    arity: ClassVar[tuple[int, int | None]] = (0, 0)
    #: ``tick()`` keeps ``self.status`` itself, as BehaviorTree.CPP's ``executeTick`` would.
    keeps_status: ClassVar[bool] = False
    #: The node's own logic reads its stored status when it is not RUNNING, so a parent that finishes
    #: must really set it back to IDLE (True unless a class knows better: resetting costs a store).
    reads_own_status: ClassVar[bool] = True

    def __init__(self, name: str | None = None) -> None:
        self.name = name or self.type_id or type(self).__name__
        self.id = -1
        self.parent: Node | None = None
        self.children: list[Node] = []
        self.blackboard: Blackboard | None = None
        self.twin: str | None = None
        self.source: tuple[str, int] | None = None
        self.tree: Any = None
        self.status = IDLE
        #: Pre/post-condition scripts (``scripting.conditions.NodeScripts``), when the file gives any.
        self.scripts: Any = None
        # port name -> converted literal, or port name -> blackboard key
        self._literals: dict[str, Any] = {}
        self._refs: dict[str, str] = {}
        self._raw: dict[str, str] = {}
        self._port_decl: dict[str, Port] = {p.name: p for p in type(self).ports}

    # ---- ticking -------------------------------------------------------------------------------------
    def tick(self) -> int:
        raise NotImplementedError(f"{type(self).__name__} must implement tick()")

    def halt(self) -> None:
        """BehaviorTree.CPP's ``halt()``: stop a RUNNING node and forget its progress (status IDLE)."""

    def execute(self) -> int:
        """BehaviorTree.CPP's ``executeTick()`` without scripts: tick, then keep the status (not SKIPPED)."""
        s = self.tick()
        if s != SKIPPED:
            self.status = s
        return s

    def halt_node(self) -> None:
        """BehaviorTree.CPP's ``haltNode()``: ``halt()``, then the ``_onHalted`` script."""
        self.halt()
        if self.scripts is not None:
            self.scripts.halted(self)

    def reset(self) -> None:
        """What a parent does to a child it stops or finishes with: halt it if RUNNING, then IDLE."""
        if self.status == RUNNING:
            self.halt_node()
        self.status = IDLE

    @property
    def stateful(self) -> bool:
        """True when a parent must ``reset`` this node: its status or its halting matters."""
        return self.keeps_status or self.scripts is not None or type(self).halt is not Node.halt

    @property
    def status_matters(self) -> bool:
        """True when this node's stored status other than RUNNING changes what it does next."""
        return self.scripts is not None or type(self).reads_own_status

    def tick_callable(self) -> Callable[[], int]:
        """The cheapest callable doing this node's tick (subclasses hand over a bare function)."""
        return self.tick

    def fast_tick(self, keep: bool = False) -> Callable[[], int]:
        """The callable the parent puts in its loop; ``keep``: the parent reads this node's status."""
        if self.scripts is not None:
            return self.scripts.wrap(self)
        if self.keeps_status:
            return self.tick_callable()
        if keep or self.stateful:
            return self.execute
        return self.tick_callable()

    def wake_up(self) -> None:
        """Ask the tree to tick again at once (BehaviorTree.CPP's ``emitWakeUpSignal``)."""
        self.tree.wake[0] = True

    def compile(self, tree: Any) -> None:
        """Called once, children first, when the tree is assembled."""
        self.tree = tree

    def collect(self, status: int, out: dict[int, int]) -> None:
        """Record this node (reached this tick with ``status``) and whatever it reached below."""
        out[self.id] = status

    # ---- structure -----------------------------------------------------------------------------------
    def add(self, *children: Node) -> Node:
        for child in children:
            child.parent = self
            self.children.append(child)
        return self

    def walk(self):
        """This node and every node below, depth first (the order of node ids)."""
        stack = [self]
        while stack:
            node = stack.pop()
            yield node
            stack.extend(reversed(node.children))

    @property
    def label(self) -> str:
        """The name a script or a JSON status line uses for this node (unique in its tree)."""
        return self.tree.label_of(self) if self.tree is not None else self.name

    # ---- ports ---------------------------------------------------------------------------------------
    def set_port(self, name: str, text: str, port: Port | None = None) -> None:
        """Bind a port to a ``{key}`` reference or a literal (converted now; ``ValueError`` if it can't be)."""
        port = port or self._port_decl.get(name) or Port(name)
        self._port_decl.setdefault(name, port)
        self._raw[name] = text
        key = blackboard_key(text, name)
        if key is not None:
            self._refs[name] = key
            self._literals.pop(name, None)
        else:
            self._literals[name] = port.convert(text) if port.direction != OUTPUT else text
            self._refs.pop(name, None)

    def raw_port(self, name: str) -> str | None:
        """The port's text as the file wrote it (``None`` when the file does not set it)."""
        return self._raw.get(name)

    def get_input(self, name: str, default: Any = PortError) -> Any:
        """The value of an input port: its literal, or the blackboard entry it refers to (converted)."""
        if name in self._literals:
            return self._literals[name]
        key = self._refs.get(name)
        if key is None:
            if default is not PortError:
                return default
            raise PortError(f"{self.name}: input port {name!r} is not mapped")
        try:
            value = self.blackboard.get(key)
        except KeyError:
            if default is not PortError:
                return default
            raise PortError(f"{self.name}: port {name!r} refers to {{{key}}}, which is not on the blackboard") from None
        port = self._port_decl.get(name)
        if isinstance(value, str) and port is not None and port.type not in (None, str):
            value = port.convert(value)
        return value

    def set_output(self, name: str, value: Any) -> None:
        """Write an output port's blackboard entry."""
        key = self._refs.get(name)
        if key is None:
            raise PortError(f"{self.name}: output port {name!r} is not mapped to a {{key}}")
        port = self._port_decl.get(name)
        if port is not None and port.direction == INPUT:
            raise PortError(f"{self.name}: port {name!r} is an input port")
        self.blackboard.set(key, value)

    def port_texts(self) -> dict[str, str]:
        """The ports as XML attribute strings (for saving)."""
        out = {name: "{" + key + "}" for name, key in self._refs.items()}
        for name, value in self._literals.items():
            out[name] = ("true" if value else "false") if isinstance(value, bool) else str(value)
        return out

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} id={self.id}>"


class Leaf(Node):
    """A node without children: Actions, Conditions and Flipper."""

    arity = (0, 0)


class Control(Node):
    """A composite node. Compiles its children's callables into one tuple; keeps its own status."""

    kind = CONTROL
    arity = (1, None)
    keeps_status = True
    #: The node reads its children's statuses (prev_status in BehaviorTree.CPP): they must keep one.
    reads_child_status: ClassVar[bool] = False

    def compile(self, tree: Any) -> None:
        super().compile(tree)
        keep = self.reads_child_status
        kids = self.children
        self._ticks = tuple(child.fast_tick(keep) for child in kids)
        self._stateful = tuple(c for c in kids if keep or c.stateful)
        #: the stateful children whose stored status matters (set back to IDLE even when not RUNNING)
        self._reset_idle = tuple(c for c in self._stateful if keep or c.status_matters)
        self._n = len(self._ticks)
        self._first = 0
        self._last = -1

    def reset_children(self) -> None:
        """BehaviorTree.CPP's ``resetChildren``: halt the RUNNING children, every child IDLE."""
        for c in self._stateful:
            if c.status == RUNNING:
                c.halt_node()
            c.status = IDLE

    def halt_child(self, index: int) -> None:
        """BehaviorTree.CPP's ``haltChild(i)``."""
        child = self.children[index]
        if child in self._stateful:
            child.reset()

    def halt(self) -> None:
        self.reset_children()
        self.status = IDLE


class Decorator(Node):
    """A node with exactly one child. Records the status its child returned this tick (``-1``: not ticked)."""

    kind = DECORATOR
    arity = (1, 1)
    keeps_status = True
    reads_own_status = False
    reads_child_status: ClassVar[bool] = False

    def compile(self, tree: Any) -> None:
        super().compile(tree)
        self.child = self.children[0]
        keep = self.reads_child_status
        self._child_tick = self.child.fast_tick(keep)
        self._child_stateful = keep or self.child.stateful
        self._child_status = -1

    def reset_child(self) -> None:
        """BehaviorTree.CPP's ``resetChild``: halt the child if RUNNING, then IDLE."""
        if self._child_stateful:
            self.child.reset()

    def relay(self) -> int:
        """Tick the child and return what it returned as the node's own status (stored unless SKIPPED);
        a child that finished is reset."""
        s = self._child_tick()
        self._child_status = s
        if s in COMPLETED:
            self.reset_child()
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        self.reset_child()
        self.status = IDLE

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        if self._child_status >= 0:
            self.child.collect(self._child_status, out)
