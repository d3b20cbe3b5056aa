"""Execution nodes (leaves): Actions, Conditions, the seed's Flipper, twins, and the built-in constants.

* ``Action``: subclass and override ``tick()`` (returns SUCCESS, FAILURE or RUNNING).
* ``StatefulAction``: override ``on_start``, ``on_running`` and ``on_halted`` (BehaviorTree.CPP's
  StatefulActionNode): ``on_start`` on the first tick, ``on_running`` while it keeps returning RUNNING,
  ``on_halted`` when a parent stops ticking it while RUNNING.
* ``Condition``: override ``check()`` returning a bool (or SUCCESS/FAILURE); RUNNING is an error.
* Function leaves (``FunctionAction``, ``FunctionCondition``) wrap a plain function taking no argument
  or the node (to read its ports); a function Action *is* its parent's tick callable, with no wrapper.
* ``Flipper`` (the seed's Algorithm 8): SUCCESS, FAILURE, SUCCESS, ... on successive ticks.
* ``TwinLeaf``: one position of a group of attached leaves sharing one implementation and one status.

A leaf keeps a status (``Node.status``) only when something reads it: its own ``StatefulAction`` logic,
its pre/post-condition scripts, a ``halt`` to call, or a parent that asks (Repeat, the async sequences).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from functools import partial

from .errors import TickError
from .node import ACTION, CONDITION, Leaf
from .status import COMPLETED, FAILURE, IDLE, NAMES, RUNNING, SKIPPED, SUCCESS


class Action(Leaf):
    """A synchronous or stateless action: override ``tick()``."""

    kind = ACTION


class StatefulAction(Action):
    """An action that runs over several ticks and can be halted (BehaviorTree.CPP's StatefulActionNode)."""

    keeps_status = True

    def on_start(self) -> int:
        raise NotImplementedError

    def on_running(self) -> int:
        raise NotImplementedError

    def on_halted(self) -> None:
        """Clean up when halted while RUNNING (default: nothing)."""

    def tick(self) -> int:
        prev = self.status
        if prev == IDLE:
            s = self.on_start()
        elif prev == RUNNING:
            s = self.on_running()
        else:
            return prev  # finished and not reset by its parent: BehaviorTree.CPP returns the same again
        if s != SKIPPED:
            self.status = s
        return s

    @property
    def running(self) -> bool:
        return self.status == RUNNING

    def halt(self) -> None:
        if self.status == RUNNING:
            self.on_halted()
        self.status = IDLE


def _condition_result(node: Leaf, value) -> int:
    """SUCCESS/FAILURE for what a condition returned; anything else (RUNNING included) is an error."""
    if value is True:
        return SUCCESS
    if value is False:
        return FAILURE
    if value in COMPLETED:
        return int(value)
    shown = NAMES[value] if type(value) is int and 0 <= value < len(NAMES) else repr(value)
    raise TickError(
        f"Condition {node.name!r} ({node.type_id}) returned {shown}; a Condition returns SUCCESS or FAILURE"
    )


class Condition(Leaf):
    """A boolean check: override ``check()``."""

    kind = CONDITION

    def check(self) -> bool:
        raise NotImplementedError

    def tick(self) -> int:
        r = self.check()
        if r is True:
            return SUCCESS
        if r is False:
            return FAILURE
        return _condition_result(self, r)


def _takes_node(fn: Callable) -> bool:
    """True when ``fn`` wants the node as its argument (to read ports or the blackboard)."""
    try:
        params = [
            p
            for p in inspect.signature(fn).parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty
        ]
    except (TypeError, ValueError):
        return False
    return len(params) >= 1


class FunctionAction(Action):
    """An Action from a function ``fn()`` or ``fn(node)`` returning a status."""

    def __init__(self, fn: Callable, name: str | None = None) -> None:
        super().__init__(name)
        self.fn = fn
        self._call = partial(fn, self) if _takes_node(fn) else fn

    def tick_callable(self):
        return self._call

    def tick(self) -> int:
        return self._call()


class FunctionCondition(Condition):
    """A Condition from a function ``fn()`` or ``fn(node)`` returning a bool (or SUCCESS/FAILURE)."""

    def __init__(self, fn: Callable, name: str | None = None) -> None:
        super().__init__(name)
        self.fn = fn
        self.check = partial(fn, self) if _takes_node(fn) else fn

    def tick_callable(self):
        """A closure over the function: no attribute look-up of ours when the parent calls it."""
        check, node = self.check, self

        def tick(success: int = SUCCESS, failure: int = FAILURE) -> int:
            r = check()
            if r is True:
                return success
            if r is False:
                return failure
            return _condition_result(node, r)

        return tick


class Flipper(Leaf):
    """The seed's Flipper: SUCCESS on the first tick, then FAILURE, SUCCESS, ... one change per tick."""

    kind = CONDITION
    type_id = "Flipper"

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._next = SUCCESS

    def tick(self) -> int:
        s = self._next
        self._next = FAILURE if s == SUCCESS else SUCCESS
        return s


class TwinGroup:
    """Attached leaves: one implementation (one state), one status shared by every member."""

    def __init__(self, name: str, impl: Leaf) -> None:
        self.name = name
        self.impl = impl
        self.members: list[TwinLeaf] = []
        self.status = 0

    def set_status(self, status: int) -> None:
        """Set the group's status (the seed's debug mode: setting one twin sets all)."""
        self.status = status


class TwinLeaf(Leaf):
    """One position of a twin group; ticking it ticks the shared implementation."""

    def __init__(self, group: TwinGroup, name: str | None = None) -> None:
        self.kind = group.impl.kind
        self.type_id = group.impl.type_id
        self.ports = group.impl.ports
        self.group = group
        super().__init__(name or group.impl.name)
        self.twin = group.name
        group.members.append(self)

    def compile(self, tree) -> None:
        super().compile(tree)
        impl = self.group.impl
        if impl.tree is None:
            impl.compile(tree)
        self._impl_tick = impl.fast_tick()

    def tick(self) -> int:
        s = self._impl_tick()
        self.group.status = s
        return s

    @property
    def status(self) -> int:
        """The shared implementation's stored status."""
        return self.group.impl.status

    @status.setter
    def status(self, value: int) -> None:
        self.group.impl.status = value

    @property
    def stateful(self) -> bool:
        return self.group.impl.stateful

    @property
    def status_matters(self) -> bool:
        return self.group.impl.status_matters

    def fast_tick(self, keep: bool = False):
        if keep:
            self._impl_tick = self.group.impl.fast_tick(True)
        return self.tick

    def reset(self) -> None:
        self.group.impl.reset()

    def halt(self) -> None:
        self.group.impl.halt()

    def get_input(self, name, *default):
        return self.group.impl.get_input(name, *default)

    def port_texts(self) -> dict[str, str]:
        return self.group.impl.port_texts()


__all__ = [
    "RUNNING",
    "Action",
    "Condition",
    "Flipper",
    "FunctionAction",
    "FunctionCondition",
    "StatefulAction",
    "TwinGroup",
    "TwinLeaf",
]
