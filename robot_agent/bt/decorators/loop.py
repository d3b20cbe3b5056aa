"""LoopInt, LoopBool, LoopDouble, LoopString: pop a value from ``queue`` into ``value`` and tick the child,
once per cycle, until the queue is empty (then ``if_empty``, default SUCCESS) or the child fails.

``queue`` is a literal ``"1;2;3"`` (copied each time the node starts) or a blackboard entry: a
``collections.deque`` is consumed in place, as BehaviorTree.CPP's shared queue; a list or tuple is copied
once; a string is split at ``;``. The node returns RUNNING between cycles.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from ..errors import PortError
from ..node import Decorator
from ..ports import CONVERTERS, blackboard_key, inout_port, input_port, output_port
from ..status import COMPLETED, FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, node_status


class _LoopNode(Decorator):
    reads_own_status = True
    item_type: Any = str

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._child_running = False
        self._queue: deque | None = None
        self._static: list | None = None

    def _parse(self, text: str) -> list:
        conv = CONVERTERS.get(self.item_type, self.item_type)
        return [conv(part) for part in text.split(";") if part != ""]

    def compile(self, tree) -> None:
        super().compile(tree)
        raw = self.raw_port("queue")
        if raw is not None and blackboard_key(raw, "queue") is None:
            self._static = self._parse(raw)

    def _from_blackboard(self) -> None:
        key = self._refs.get("queue")
        if key is None or key not in self.blackboard:
            return
        value = self.blackboard.get(key)
        if isinstance(value, deque):
            self._queue = value
        elif self._queue is None:
            if isinstance(value, (list, tuple)):
                self._queue = deque(value)
            elif isinstance(value, str):
                self._queue = deque(self._parse(value))
            else:
                raise PortError(f"{self.name}: port 'queue' must hold a deque, a list or a string")

    def tick(self) -> int:
        self._child_status = -1
        popped = False
        if self.status == IDLE:
            self._child_running = False
            self._queue = deque(self._static) if self._static is not None else None
        if not self._child_running:
            if self._static is None:
                self._from_blackboard()
            if self._queue:
                self.set_output("value", self._queue.popleft())
                popped = True
        if not popped and not self._child_running:
            s = self.get_input("if_empty", SUCCESS)
            if s != SKIPPED:
                self.status = s
            return s
        if self.status == IDLE:
            self.status = RUNNING
        s = self._child_tick()
        self._child_status = s
        self._child_running = s == RUNNING
        if s in COMPLETED:
            self.reset_child()
        if s == FAILURE:
            self.status = FAILURE
            return FAILURE
        self.status = RUNNING
        return RUNNING

    def halt(self) -> None:
        self._child_running = False
        super().halt()


def _loop(type_id: str, item_type: Any) -> type[_LoopNode]:
    ports = (
        inout_port("queue", str, description="values to loop over: a {key} or a literal 'a;b;c'"),
        input_port("if_empty", node_status, "SUCCESS", "status when the queue is empty: SUCCESS, FAILURE, SKIPPED"),
        output_port("value", item_type, description="the value popped this cycle"),
    )
    return type(type_id, (_LoopNode,), {"type_id": type_id, "item_type": item_type, "ports": ports})


LoopInt = _loop("LoopInt", int)
LoopBool = _loop("LoopBool", bool)
LoopDouble = _loop("LoopDouble", float)
LoopString = _loop("LoopString", str)
