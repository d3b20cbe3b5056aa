"""The base of every node: identity, children, ports, halting and the hooks the tree compiles.

Ticking is plain method calls returning int statuses. Each node hands its parent the callable to put in
its hot loop (``fast_tick``): a composite loops over a tuple of those, so a tick costs one call per node
and no attribute look-ups of ours. A node does not store its own status on every tick; the tree rebuilds
a snapshot on demand from what each composite records about how far it got (``collect``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from .blackboard import Blackboard
from .errors import PortError
from .ports import INPUT, OUTPUT, Port, blackboard_key

CONTROL, DECORATOR, ACTION, CONDITION, SUBTREE = "Control", "Decorator", "Action", "Condition", "SubTree"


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

    def __init__(self, name: str | None = None) -> None:
        self.name = name or self.type_id or type(self).__name__
        self.id = -1
        self.parent: Node | None = None
        self.children: list[Node] = []
        self.blackboard: Blackboard | None = None
        self.twin: str | None = None
        self.source: tuple[str, int] | None = None
        self.tree: Any = None
        # port name -> converted literal, or port name -> blackboard key
        self._literals: dict[str, Any] = {}
        self._refs: dict[str, str] = {}
        self._port_decl: dict[str, Port] = {p.name: p for p in type(self).ports}

    # ---- ticking -------------------------------------------------------------------------------------
    def tick(self) -> int:
        raise NotImplementedError(f"{type(self).__name__} must implement tick()")

    def halt(self) -> None:
        """Stop a RUNNING node (its status goes back to IDLE). Idempotent and cheap when not running."""

    def fast_tick(self) -> Callable[[], int]:
        """The callable the parent puts in its loop."""
        return self.tick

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
        key = blackboard_key(text, name)
        if key is not None:
            self._refs[name] = key
            self._literals.pop(name, None)
        else:
            self._literals[name] = port.convert(text) if port.direction != OUTPUT else text
            self._refs.pop(name, None)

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
    """A composite node. Compiles its children's ``fast_tick`` callables into one tuple."""

    kind = CONTROL
    arity = (1, None)

    def compile(self, tree: Any) -> None:
        super().compile(tree)
        self._ticks = tuple(child.fast_tick() for child in self.children)
        self._n = len(self._ticks)
        self._first = 0
        self._last = -1

    def halt_child(self, index: int) -> None:
        if 0 <= index < len(self.children):
            self.children[index].halt()


class Decorator(Node):
    """A node with exactly one child. Records the status its child returned this tick (``-1``: not ticked)."""

    kind = DECORATOR
    arity = (1, 1)

    def compile(self, tree: Any) -> None:
        super().compile(tree)
        self.child = self.children[0]
        self._child_tick = self.child.fast_tick()
        self._child_status = -1

    def halt(self) -> None:
        self.child.halt()

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        if self._child_status >= 0:
            self.child.collect(self._child_status, out)
