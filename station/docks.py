"""Charging docks: reservations granted or queued in arrival order, freed on release, undock or death.

Robots re-send a request until they hear an answer (loss), so every answer
is idempotent: asking again for a dock already held gets the same dock.
"""

from __future__ import annotations

import math

from protocol.messages import DockAction, DockGrant, DockRequest, DockReservation, Point, Pose

from .records import DockState


def ring(pose: Pose, n: int, radius: float = 1.0) -> list[Point]:
    """Dock positions on a circle around the station, when the map defines none."""
    return [
        Point(x=pose.x + radius * math.cos(pose.theta + 2 * math.pi * i / n),
              y=pose.y + radius * math.sin(pose.theta + 2 * math.pi * i / n))
        for i in range(n)
    ]  # fmt: skip


class Docks:
    """The docks of one station; ``changed`` tells the server to persist ``state``."""

    def __init__(self, station: str, positions: list[Point], state: DockState | None = None) -> None:
        self.station = station
        self.positions = positions
        self.state = state or DockState()
        holders = list(self.state.holders[: len(positions)])
        self.state.holders = holders + [None] * (len(positions) - len(holders))
        self.changed = False

    @property
    def total(self) -> int:
        return len(self.positions)

    @property
    def free(self) -> int:
        return sum(h is None for h in self.state.holders)

    def dock_of(self, robot: str) -> int | None:
        return next((i for i, h in enumerate(self.state.holders) if h == robot), None)

    def request(self, req: DockRequest, t: float) -> list[DockReservation]:
        """Answer a reserve or release; a release may also grant the dock to the first in the queue."""
        if req.action == DockAction.RELEASE:
            return self._release(req.robot, t, req.seq)
        dock = self.dock_of(req.robot)
        if dock is None and req.robot not in self.state.queue:
            free = next((i for i, h in enumerate(self.state.holders) if h is None), None)
            if free is not None:
                self.state.holders[free] = req.robot
                dock = free
            else:
                self.state.queue.append(req.robot)
            self.changed = True
        if dock is not None:
            return [self._granted(req.robot, dock, t, req.seq)]
        return [self._queued(req.robot, t, req.seq)]

    def robot_gone(self, robot: str, t: float) -> list[DockReservation]:
        """The robot died or left the dock: free what it held, grant the next in line."""
        return self._release(robot, t, 0, answer=False)

    def _release(self, robot: str, t: float, seq: int, answer: bool = True) -> list[DockReservation]:
        out: list[DockReservation] = []
        if robot in self.state.queue:
            self.state.queue.remove(robot)
            self.changed = True
        dock = self.dock_of(robot)
        if dock is not None:
            self.state.holders[dock] = None
            self.changed = True
            if self.state.queue:
                nxt = self.state.queue.pop(0)
                self.state.holders[dock] = nxt
                out.append(self._granted(nxt, dock, t, 0))
                out.extend(self._queued(r, t, 0) for r in self.state.queue)
        if answer:
            out.insert(0, DockReservation(robot=robot, station=self.station, status=DockGrant.RELEASED, seq=seq, t=t))
        return out

    def _granted(self, robot: str, dock: int, t: float, seq: int) -> DockReservation:
        return DockReservation(
            robot=robot,
            station=self.station,
            status=DockGrant.GRANTED,
            dock=dock,
            position=self.positions[dock],
            seq=seq,
            t=t,
        )

    def _queued(self, robot: str, t: float, seq: int) -> DockReservation:
        return DockReservation(
            robot=robot,
            station=self.station,
            status=DockGrant.QUEUED,
            queue_position=self.state.queue.index(robot) + 1,
            seq=seq,
            t=t,
            reason=f"all {self.total} docks taken",
        )
