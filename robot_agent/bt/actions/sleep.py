"""Sleep msec: RUNNING until ``msec`` of the tree's clock (simulated time) have passed; 0 succeeds at once."""

from __future__ import annotations

from ..leaves import StatefulAction
from ..ports import input_port
from ..status import RUNNING, SUCCESS


class Sleep(StatefulAction):
    type_id = "Sleep"
    ports = (input_port("msec", int, description="milliseconds of simulated time"),)

    def compile(self, tree) -> None:
        super().compile(tree)
        self._clock = tree.clock
        self._until = 0.0

    def on_start(self) -> int:
        msec = self.get_input("msec")
        if msec <= 0:
            return SUCCESS
        self._until = self._clock() + msec / 1000.0
        return RUNNING

    def on_running(self) -> int:
        return RUNNING if self._clock() < self._until else SUCCESS
