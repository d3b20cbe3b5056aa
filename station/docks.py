"""Charging docks and their queue: a dock, or a waiting spot and a place in line, moved up as docks free.

A robot asking for a dock gets one if one is free; else it joins the queue and is given a waiting spot
(``station.waiting``: clear of the docks' approach), which it keeps until a dock is granted; when a dock
frees the first in line gets it and everyone behind moves up a place. Who holds which dock and who waits
in which order is the ``DockState`` the server stores in SQLite, so a restarted station keeps its queue
(spots follow the queue's order then).

Every change of a robot's reservation gets a new ``rseq``; the reservation is re-sent every
``resend_s`` until the robot acknowledges it (``DockRequest.acked``), like awards, so a lost grant or
move-up is never lost for good. A request from a robot that already knows its reservation needs no
answer. Answers are idempotent: asking again for a dock already held gets the same dock.
"""

from __future__ import annotations

import math

from protocol.messages import DockAction, DockGrant, DockRequest, DockReservation, Point, Pose

from .records import DockState
from .waiting import APPROACH_M


def ring(pose: Pose, n: int, radius: float = 1.0) -> list[Point]:
    """Dock positions on a circle around the station, when the map defines none."""
    return [
        Point(x=pose.x + radius * math.cos(pose.theta + 2 * math.pi * i / n),
              y=pose.y + radius * math.sin(pose.theta + 2 * math.pi * i / n))
        for i in range(n)
    ]  # fmt: skip


class Docks:
    """The docks of one station; ``changed`` tells the server to persist ``state``."""

    def __init__(self, station: str, positions: list[Point], state: DockState | None = None, *,
                 resend_s: float = 1.0) -> None:  # fmt: skip
        self.station = station
        self.positions = positions
        self.state = state or DockState()
        holders = list(self.state.holders[: len(positions)])
        self.state.holders = holders + [None] * (len(positions) - len(holders))
        self.changed = False
        self.resend_s = resend_s
        #: Waiting spots (``station.waiting``), and which spot each queued robot was given.
        self.spots: list[Point] = []
        self.spot_of: dict[str, int] = {}
        #: Each robot's reservation number, the last one it acknowledged, and when it was last sent.
        self.rseq: dict[str, int] = {}
        self.acked: dict[str, int] = {}
        self.sent_at: dict[str, float] = {}
        self._last_rseq = 0
        #: Robots of a stored state: their reservations are sent again at the first ``resend``.
        self._restored = [r for r in [*self.state.holders, *self.state.queue] if r]

    @property
    def total(self) -> int:
        return len(self.positions)

    @property
    def free(self) -> int:
        return sum(h is None for h in self.state.holders)

    def dock_of(self, robot: str) -> int | None:
        return next((i for i, h in enumerate(self.state.holders) if h == robot), None)

    def set_spots(self, spots: list[Point]) -> None:
        """The waiting spots (from the map); robots already queued get theirs in queue order."""
        self.spots = list(spots)
        self.spot_of = {}
        for robot in self.state.queue:
            self._give_spot(robot)

    # Requests ---------------------------------------------------------------------------------------
    def request(self, req: DockRequest, t: float) -> list[DockReservation]:
        """Answer a reserve or release; a release may also grant the dock to the first in the queue."""
        if req.action == DockAction.RELEASE:
            return self._release(req.robot, t, req.seq)
        robot = req.robot
        if req.acked:
            self.acked[robot] = max(self.acked.get(robot, 0), req.acked)
        if self.dock_of(robot) is None and robot not in self.state.queue:
            free = next((i for i, h in enumerate(self.state.holders) if h is None), None)
            if free is not None:
                self.state.holders[free] = robot
            elif self.spots and len(self.spot_of) >= len(self.spots):
                why = f"all {self.total} docks taken and all {len(self.spots)} waiting spots too"
                return [DockReservation(robot=robot, station=self.station, status=DockGrant.DENIED, seq=req.seq,
                                        t=t, reason=why)]  # fmt: skip
            else:
                self.state.queue.append(robot)
                self._give_spot(robot)
            self.changed = True
            self._bump(robot, t)
        if robot in self.rseq and self.acked.get(robot, 0) >= self.rseq[robot]:
            return []  # it knows its reservation already
        self.sent_at[robot] = t
        return [self._current(robot, t, req.seq)]

    def robot_gone(self, robot: str, t: float) -> list[DockReservation]:
        """The robot died or left the dock: free what it held, grant the next in line."""
        return self._release(robot, t, 0, answer=False)

    def resend(self, t: float) -> list[DockReservation]:
        """Reservations not acknowledged ``resend_s`` after they were last sent (all, after a restart)."""
        for robot in self._restored:
            if robot in self.state.queue or self.dock_of(robot) is not None:
                self._bump(robot, t)
                self.sent_at[robot] = -math.inf
        self._restored = []
        out = []
        for robot in sorted(self.rseq):
            if self.acked.get(robot, 0) < self.rseq[robot] and t - self.sent_at.get(robot, -math.inf) >= self.resend_s:
                self.sent_at[robot] = t
                out.append(self._current(robot, t, 0))
        return out

    # Changes ----------------------------------------------------------------------------------------
    def _release(self, robot: str, t: float, seq: int, answer: bool = True) -> list[DockReservation]:
        out: list[DockReservation] = []
        moved, granted = False, None
        if robot in self.state.queue:
            self.state.queue.remove(robot)
            self.spot_of.pop(robot, None)
            self.changed = moved = True
        dock = self.dock_of(robot)
        if dock is not None:
            self.state.holders[dock] = None
            self.changed = True
            if self.state.queue:
                nxt = self.state.queue.pop(0)
                self.spot_of.pop(nxt, None)
                self.state.holders[dock] = granted = nxt
                moved = True
        for r in (self.rseq, self.acked, self.sent_at):
            r.pop(robot, None)
        if moved:  # the granted one and everyone behind it move up: each is told until it acknowledges
            for r in ([granted] if granted else []) + self.state.queue:
                self._bump(r, t)
                self.sent_at[r] = t
                out.append(self._current(r, t, 0))
        if answer:
            out.insert(0, DockReservation(robot=robot, station=self.station, status=DockGrant.RELEASED, seq=seq, t=t))
        return out

    def _bump(self, robot: str, t: float) -> None:
        rseq = max(self._last_rseq + 1, int(t * 1000) * 64 + 1)  # rises across a restart as simulated time does
        self._last_rseq = self.rseq[robot] = rseq
        self.sent_at[robot] = -math.inf

    def _give_spot(self, robot: str) -> None:
        taken = set(self.spot_of.values())
        spot = next((i for i in range(len(self.spots)) if i not in taken), None)
        if spot is not None:
            self.spot_of[robot] = spot

    # Answers ----------------------------------------------------------------------------------------
    def _current(self, robot: str, t: float, seq: int) -> DockReservation:
        dock = self.dock_of(robot)
        common = dict(robot=robot, station=self.station, seq=seq, t=t, rseq=self.rseq.get(robot, 0),
                      approach=list(self.positions), approach_m=APPROACH_M)  # fmt: skip
        if dock is not None:
            return DockReservation(status=DockGrant.GRANTED, dock=dock, position=self.positions[dock], **common)
        spot = self.spot_of.get(robot)
        return DockReservation(
            status=DockGrant.QUEUED,
            queue_position=self.state.queue.index(robot) + 1,
            wait_at=self.spots[spot] if spot is not None else None,
            reason=f"all {self.total} docks taken",
            **common,
        )
