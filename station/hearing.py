"""When the station last heard each robot, and which holders have been silent too long (protocol/lease.py).

A robot takes no sub-task step once its owner station has been silent for the lease, so the station
re-auctions a holder's tasks only after ``silence_s`` (the lease plus a margin) without a word from it,
by the simulated stamps of what it said: its ``RobotInfo`` (every 2 s), bids, acknowledgements, progress
reports and task status. A lost liveliness token (a crash, or a partition Zenoh noticed) waits as long,
from the last word: in a partition the robot may still be driving until its own lease runs out.
"""

from __future__ import annotations

import math


class Hearing:
    """The latest stamp heard from each robot, and the robots whose liveliness was lost meanwhile."""

    def __init__(self, silence_s: float) -> None:
        self.silence_s = silence_s
        #: robot -> the latest simulated stamp of anything it said.
        self.last: dict[str, float] = {}
        #: robot -> why its token went (liveliness lost), until its tasks are re-auctioned.
        self.lost: dict[str, str] = {}
        #: Robots whose tasks went to others for their silence, and those of them heard again since.
        self.silenced: set[str] = set()
        self.back: set[str] = set()

    def heard(self, robot: str, t: float) -> None:
        if math.isfinite(t):
            self.last[robot] = max(self.last.get(robot, -math.inf), t)
            if robot in self.silenced:
                self.silenced.discard(robot)
                self.back.add(robot)

    def due(self, robot: str, now: float) -> bool:
        """Silent for ``silence_s`` (or never heard at all): its tasks may go to others."""
        return now >= self.last.get(robot, -math.inf) + self.silence_s

    def silent(self, holders: list[str], now: float) -> list[tuple[str, str]]:
        """(robot, why) of each holder silent for too long. A holder never heard (held from before a
        restart) is given the whole wait from now."""
        out = []
        for robot in holders:
            self.last.setdefault(robot, now)
            if self.due(robot, now):
                lost = self.lost.pop(robot, None)
                why = f"not heard since t={self.last[robot]:g} (lease + margin {self.silence_s:g} s)"
                out.append((robot, f"{lost}, {why}" if lost else why))
                self.silenced.add(robot)
        return out
