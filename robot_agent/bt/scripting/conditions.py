"""Pre- and post-condition attributes of any node (BehaviorTree.CPP 4's ``PreCond`` and ``PostCond``).

Pre-conditions, checked in this order when the node is IDLE: ``_failureIf`` (true: FAILURE without
ticking), ``_successIf`` (true: SUCCESS), ``_skipIf`` (true: SKIPPED), ``_while`` (false: SKIPPED).
While the node is RUNNING only ``_while`` is checked: false halts the node and returns SKIPPED.
Post-conditions, run when the node finishes: ``_onSuccess`` or ``_onFailure``, then ``_post``;
``_onHalted`` runs when a parent halts the node while it is RUNNING.

``NodeScripts.wrap`` gives the parent the node's tick with these around it; nodes without any of the
attributes are not wrapped and pay nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS
from . import Environment, Script

PRE = ("_failureIf", "_successIf", "_skipIf", "_while")
POST = ("_onSuccess", "_onFailure", "_onHalted", "_post")
ATTRIBUTES = PRE + POST
_PRE_RESULT = {"_failureIf": FAILURE, "_successIf": SUCCESS, "_skipIf": SKIPPED}


@dataclass
class NodeScripts:
    """The parsed condition scripts of one node."""

    pre: list[tuple[str, Script]] = field(default_factory=list)
    post: dict[str, Script] = field(default_factory=dict)
    env: Environment | None = None

    @classmethod
    def from_attributes(cls, attrs: dict[str, str]) -> NodeScripts | None:
        """The scripts among ``attrs`` (``ScriptSyntaxError`` for one that does not parse), or ``None``."""
        pre = [(name, Script(attrs[name])) for name in PRE if name in attrs]
        post = {name: Script(attrs[name]) for name in POST if name in attrs}
        return cls(pre, post) if pre or post else None

    def environment(self, node) -> Environment:
        if self.env is None:
            self.env = Environment(node.blackboard, node.tree.enums if node.tree is not None else {})
        return self.env

    def halted(self, node) -> None:
        script = self.post.get("_onHalted")
        if script is not None:
            script(self.environment(node))

    def wrap(self, node) -> Callable[[], int]:
        """BehaviorTree.CPP's ``executeTick`` for ``node``: pre-conditions, tick, post-conditions, status."""
        inner = node.tick_callable() if node.keeps_status else node.tick
        env = self.environment(node)
        pre = tuple(self.pre)
        on_success = self.post.get("_onSuccess")
        on_failure = self.post.get("_onFailure")
        always = self.post.get("_post")
        plain_collect = node.collect

        def collect_self(status: int, out: dict[int, int]) -> None:
            out[node.id] = status  # a pre-condition decided: nothing below was reached

        def execute() -> int:
            result = -1
            current = node.status
            for name, script in pre:
                if current == IDLE:
                    if script.check(env):
                        if name != "_while":
                            result = _PRE_RESULT[name]
                            break
                    elif name == "_while":
                        result = SKIPPED
                        break
                elif current == RUNNING and name == "_while" and not script.check(env):
                    node.halt_node()
                    node.status = IDLE
                    result = SKIPPED
                    break
            if result < 0:
                node.collect = plain_collect
                s = inner()
            else:
                node.collect = collect_self
                s = result
            if s == SUCCESS:
                if on_success is not None:
                    on_success(env)
                if always is not None:
                    always(env)
            elif s == FAILURE:
                if on_failure is not None:
                    on_failure(env)
                if always is not None:
                    always(env)
            if s != SKIPPED:
                node.status = s
            return s

        return execute
