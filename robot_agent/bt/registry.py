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

from . import actions, controls, decorators
from .leaves import Flipper, FunctionAction, FunctionCondition
from .node import ACTION, CONDITION, CONTROL, DECORATOR, SUBTREE, Node
from .ports import Port

#: The seed's names (and BehaviorTree.CPP's old spellings, which its factory still registers: SequenceStar,
#: RetryUntilSuccesful) accepted on load, saved under the right-hand name.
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
        """(fewest, most) children; ``None``: any number. A node class may narrow its kind's."""
        default = {CONTROL: (1, None), DECORATOR: (1, 1)}.get(self.kind, (0, 0))
        if isinstance(self.factory, type) and issubclass(self.factory, Node) and self.kind in (CONTROL, DECORATOR):
            return self.factory.arity
        return default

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


_CONTROLS = (
    controls.Sequence,
    controls.ReactiveSequence,
    controls.SequenceWithMemory,
    controls.AsyncSequence,
    controls.Fallback,
    controls.ReactiveFallback,
    controls.AsyncFallback,
    controls.Parallel,
    controls.ParallelAll,
    controls.IfThenElse,
    controls.WhileDoElse,
    controls.TryCatch,
    controls.Switch2,
    controls.Switch3,
    controls.Switch4,
    controls.Switch5,
    controls.Switch6,
)
_DECORATORS = (
    decorators.Inverter,
    decorators.ForceSuccess,
    decorators.ForceFailure,
    decorators.KeepRunningUntilFailure,
    decorators.Repeat,
    decorators.RetryUntilSuccessful,
    decorators.Timeout,
    decorators.Delay,
    decorators.RunOnce,
    decorators.Precondition,
    decorators.LoopInt,
    decorators.LoopBool,
    decorators.LoopDouble,
    decorators.LoopString,
    decorators.SkipUnlessUpdated,
    decorators.WaitValueUpdate,
)
_ACTIONS = (
    actions.AlwaysSuccess,
    actions.AlwaysFailure,
    actions.ScriptAction,
    actions.SetBlackboard,
    actions.UnsetBlackboard,
    actions.Sleep,
    actions.WasEntryUpdated,
)
_CONDITIONS = (actions.ScriptCondition,)

BUILTINS: dict[str, NodeModel] = {
    m.id: m
    for m in (
        *(_builtin(c, CONTROL) for c in _CONTROLS),
        *(_builtin(d, DECORATOR) for d in _DECORATORS),
        *(_builtin(a, ACTION) for a in _ACTIONS),
        *(_builtin(c, CONDITION) for c in _CONDITIONS),
        # the seed's Flipper is ours: BehaviorTree.CPP needs it declared in <TreeNodesModel>
        _builtin(Flipper, CONDITION, cpp=False),
    )
}
#: The node IDs BehaviorTree.CPP 4.10's factory registers (43): ours, SubTree, and the old spellings.
CPP_BUILTIN_IDS = frozenset([m.id for m in BUILTINS.values() if m.cpp_builtin] + ["SubTree", "SequenceStar"])


def canonical_id(node_id: str) -> str:
    return ALIASES.get(node_id, node_id)


class Registry:
    """Node IDs known to a loader: the built-ins plus whatever is registered."""

    def __init__(self, builtins: bool = True) -> None:
        self._models: dict[str, NodeModel] = dict(BUILTINS) if builtins else {}
        #: Scripting enums (BehaviorTree.CPP's ``registerScriptingEnum``): name -> int.
        self.enums: dict[str, int] = {}

    def register_enum(self, name: str, value: int) -> None:
        """A name scripts (and Switch cases, and ports) read as the integer ``value``."""
        self.enums[name] = int(value)

    def register_enums(self, enum_class) -> None:
        """Every member of an ``enum.IntEnum`` (or ``Enum`` of ints), by its name."""
        for member in enum_class:
            self.register_enum(member.name, int(member.value))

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
        other.enums = dict(self.enums)
        return other
