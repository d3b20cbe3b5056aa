"""The node registry: which node IDs exist, their category and ports, and how to build them.

Built-in nodes are registered under BehaviorTree.CPP's names; the seed's names are aliases. The robot
registers its own leaves here, as functions or classes, with the ports they declare::

    reg = Registry()
    reg.condition("IsCommitted", lambda: robot.task is not None)
    reg.action("NegotiateTask", negotiate, ports=[input_port("station", str)])

    @reg.action("Perception")
    class Perception(StatefulAction): ...
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from .controls import Fallback, Parallel, ReactiveFallback, ReactiveSequence, Sequence, SequenceWithMemory
from .decorators import ForceFailure, ForceSuccess, Inverter, Repeat, RetryUntilSuccessful, Timeout
from .leaves import AlwaysFailure, AlwaysSuccess, Flipper, FunctionAction, FunctionCondition
from .node import ACTION, CONDITION, CONTROL, DECORATOR, SUBTREE, Node
from .ports import Port

#: The seed's names (and BehaviorTree.CPP 3 spellings) accepted on load, saved under the right-hand name.
ALIASES = {
    "Selector": "Fallback",
    "Invert": "Inverter",
    "Success": "ForceSuccess",
    "Failure": "ForceFailure",
    "SequenceStar": "SequenceWithMemory",
    "RetryUntilSuccesful": "RetryUntilSuccessful",
}

KINDS = (ACTION, CONDITION, CONTROL, DECORATOR, SUBTREE)


@dataclass
class NodeModel:
    """What the loader and the tools need to know about a node ID (BehaviorTree.CPP's manifest)."""

    id: str
    kind: str
    ports: tuple[Port, ...] = ()
    factory: Callable[[], Node] | None = None
    builtin: bool = False
    description: str = ""
    #: BehaviorTree.CPP ships it: not written to ``<TreeNodesModel>`` when saving.
    cpp_builtin: bool = False
    port_map: dict[str, Port] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.ports = tuple(self.ports)
        self.port_map = {p.name: p for p in self.ports}

    @property
    def arity(self) -> tuple[int, int | None]:
        return {CONTROL: (1, None), DECORATOR: (1, 1)}.get(self.kind, (0, 0))

    def create(self, name: str | None = None) -> Node:
        if self.factory is None:
            raise LookupError(f"no implementation registered for {self.kind} {self.id!r}")
        node = self.factory()
        node.type_id = self.id
        node.name = name or self.id
        node._port_decl = dict(self.port_map)
        return node


def _builtin(cls, kind: str, cpp: bool = True) -> NodeModel:
    return NodeModel(cls.type_id, kind, cls.ports, cls, builtin=True, cpp_builtin=cpp)


BUILTINS: dict[str, NodeModel] = {
    m.id: m
    for m in (
        _builtin(Sequence, CONTROL),
        _builtin(ReactiveSequence, CONTROL),
        _builtin(SequenceWithMemory, CONTROL),
        _builtin(Fallback, CONTROL),
        _builtin(ReactiveFallback, CONTROL),
        _builtin(Parallel, CONTROL),
        _builtin(Inverter, DECORATOR),
        _builtin(ForceSuccess, DECORATOR),
        _builtin(ForceFailure, DECORATOR),
        _builtin(Repeat, DECORATOR),
        _builtin(RetryUntilSuccessful, DECORATOR),
        _builtin(Timeout, DECORATOR),
        _builtin(AlwaysSuccess, ACTION),
        _builtin(AlwaysFailure, ACTION),
        # the seed's Flipper is ours: BehaviorTree.CPP needs it declared in <TreeNodesModel>
        _builtin(Flipper, CONDITION, cpp=False),
    )
}


def canonical_id(node_id: str) -> str:
    return ALIASES.get(node_id, node_id)


class Registry:
    """Node IDs known to a loader: the built-ins plus whatever is registered."""

    def __init__(self, builtins: bool = True) -> None:
        self._models: dict[str, NodeModel] = dict(BUILTINS) if builtins else {}

    def get(self, node_id: str) -> NodeModel | None:
        return self._models.get(canonical_id(node_id))

    def __contains__(self, node_id: str) -> bool:
        return canonical_id(node_id) in self._models

    def __iter__(self):
        return iter(self._models.values())

    def register(
        self,
        node_id: str,
        impl: Callable | type[Node],
        kind: str | None = None,
        ports: Iterable[Port] | None = None,
        description: str = "",
    ) -> NodeModel:
        """Register a leaf (or custom control/decorator) class, or a function leaf of ``kind``."""
        if node_id in ALIASES or node_id in BUILTINS:
            raise ValueError(f"{node_id!r} is a built-in node ID")
        if isinstance(impl, type) and issubclass(impl, Node):
            kind = kind or impl.kind
            declared = tuple(ports) if ports is not None else impl.ports
            factory = impl
        elif callable(impl):
            kind = kind or ACTION
            declared = tuple(ports or ())
            wrapper = FunctionCondition if kind == CONDITION else FunctionAction
            if kind not in (ACTION, CONDITION):
                raise ValueError(f"a function can only be an Action or a Condition, not a {kind}")

            def factory(fn=impl, wrapper=wrapper):
                return wrapper(fn)
        else:
            raise TypeError(f"{node_id!r}: register a Node subclass or a function, not {impl!r}")
        if kind not in KINDS:
            raise ValueError(f"unknown node kind {kind!r}: use one of {', '.join(KINDS)}")
        model = NodeModel(node_id, kind, declared, factory, description=description)
        self._models[node_id] = model
        return model

    def action(self, node_id: str, impl=None, *, ports: Iterable[Port] | None = None, description: str = ""):
        """Register an Action; usable as ``reg.action("Id", fn)`` or as a decorator ``@reg.action("Id")``."""
        return self._register_or_decorate(node_id, impl, ACTION, ports, description)

    def condition(self, node_id: str, impl=None, *, ports: Iterable[Port] | None = None, description: str = ""):
        """Register a Condition (function returning a bool, or a ``Condition`` subclass)."""
        return self._register_or_decorate(node_id, impl, CONDITION, ports, description)

    def _register_or_decorate(self, node_id, impl, kind, ports, description):
        if impl is None:

            def decorate(obj):
                self.register(node_id, obj, kind, ports, description)
                return obj

            return decorate
        self.register(node_id, impl, kind, ports, description)
        return impl

    def declare(self, model: NodeModel) -> None:
        """Add a model without implementation (from a file's ``<TreeNodesModel>``) unless one is known."""
        self._models.setdefault(model.id, model)

    def copy(self) -> Registry:
        other = Registry(builtins=False)
        other._models = dict(self._models)
        return other
