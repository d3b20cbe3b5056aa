"""Clocks a tree can read. A tree never reads the wall clock: its owner passes the simulation clock."""

from __future__ import annotations


class ManualClock:
    """A clock that moves only when told to: for tests, the simulator, and the debug mode."""

    __slots__ = ("now",)

    def __init__(self, start: float = 0.0) -> None:
        self.now = float(start)

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> float:
        self.now += seconds
        return self.now

    def set(self, now: float) -> None:
        self.now = float(now)
