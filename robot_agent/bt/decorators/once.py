"""RunOnce and Precondition.

``RunOnce then_skip``: tick the child until it finishes once; afterwards SKIPPED (``then_skip`` true, the
default) or the status it finished with, for ever (a halt does not reset it, as in BehaviorTree.CPP).
``Precondition if else``: tick the child while the script ``if`` holds (checked when the child is not
running), else return ``else`` (default FAILURE). As in BehaviorTree.CPP, a halt does not make it check
``if`` again: the child that was running is ticked again on the next tick.
"""

from __future__ import annotations

from ..node import Decorator
from ..ports import input_port
from ..scripting import Environment, Script
from ..status import COMPLETED, FAILURE, RUNNING, SKIPPED, node_status


class RunOnce(Decorator):
    type_id = "RunOnce"
    ports = (input_port("then_skip", bool, True, "after the first run: SKIPPED (true) or the same status"),)

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._ticked = False
        self._returned = 0

    def tick(self) -> int:
        self._child_status = -1
        skip = self.get_input("then_skip", True)
        if self._ticked:
            return SKIPPED if skip else self._returned
        self.status = RUNNING
        s = self.relay()
        if s in COMPLETED:
            self._ticked = True
            self._returned = s
        return s


class Precondition(Decorator):
    type_id = "Precondition"
    ports = (
        input_port("if", str, description="script: tick the child while it is true"),
        input_port("else", node_status, "FAILURE", "status when the script is false"),
    )

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._script: Script | None = None
        self._running = False

    def compile(self, tree) -> None:
        super().compile(tree)
        self._env = Environment(self.blackboard, tree.enums)

    def tick(self) -> int:
        self._child_status = -1
        text = self.get_input("if")
        if self._script is None or self._script.text != text:
            self._script = Script(text)
        otherwise = self.get_input("else", FAILURE)
        if not self._running:
            self._running = self._script.check(self._env)
        if not self._running:
            if otherwise != SKIPPED:
                self.status = otherwise
            return otherwise
        s = self.relay()
        if s in COMPLETED:
            self._running = False
        return s

    # no halt() of its own: BehaviorTree.CPP does not forget that the child was running when halted, so
    # the next tick resumes the child without checking ``if`` again
