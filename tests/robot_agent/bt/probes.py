"""Test leaves that return what they are told and count their ticks, starts and halts."""

from __future__ import annotations

from robot_agent.bt import RUNNING, StatefulAction


class Probe(StatefulAction):
    """Returns ``result`` (settable) from on_start/on_running; counts everything."""

    def __init__(self, name: str = "probe", result: int = 2) -> None:
        super().__init__(name)
        self.type_id = "Probe"
        self.result = result
        self.ticks = 0
        self.starts = 0
        self.halts = 0

    def on_start(self) -> int:
        self.starts += 1
        self.ticks += 1
        return self.result

    def on_running(self) -> int:
        self.ticks += 1
        return self.result

    def on_halted(self) -> None:
        self.halts += 1


def probes(*results: int) -> list[Probe]:
    return [Probe(f"p{i}", r) for i, r in enumerate(results)]


__all__ = ["RUNNING", "Probe", "probes"]
