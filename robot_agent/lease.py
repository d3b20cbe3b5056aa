"""The robot's lease on the task it holds (protocol/lease.py): no sub-task step once the owner station has
been silent for longer than ``LEASE_S``, until the owner answers.

Any word from the owner renews the lease, by the simulated stamp of the message: its ``StationInfo``
(at least every second) or a ``TaskStatus``. A robot cut off from its station (a partition, a dead
station) therefore stops within the lease, in the world's simulated time, whatever it can still hear of
the world: the station re-auctions only after the lease plus a margin, so two robots never work on one
task. On hold the robot reports its progress to the owner every ``HOLD_REPORT_S`` and waits for the
owner's ``TaskStatus`` of that task: if it names this robot the holder at its round or later, the robot
resumes; anything else and the executor drops the task as it always does.

Each hold and answer is logged with its simulated time (``lease: holding ...``, ``lease: ... answered
...``): the chaos checks read them back (fleet/chaos/partition_checks.py).
"""

from __future__ import annotations

import logging
import math

from protocol.lease import HOLD_REPORT_S, LEASE_S
from protocol.messages import TaskState, TaskStatus

log = logging.getLogger("btfleet.robot.lease")

HELD_STATES = (TaskState.ASSIGNED, TaskState.UNDERWAY, TaskState.TRANSFERRING)


class OwnerLease:
    """When each station was last heard, and the task on hold, if any."""

    def __init__(self, lease_s: float = LEASE_S, report_s: float = HOLD_REPORT_S) -> None:
        self.lease_s = lease_s
        self.report_s = report_s
        #: station -> the latest simulated stamp heard from it.
        self.heard: dict[str, float] = {}
        #: (task id, round) held without sub-task steps until its owner answers.
        self.hold: tuple[str, int] | None = None
        self.hold_t = 0.0
        self._reported_at = -math.inf
        self.holds = 0

    def heard_from(self, station: str, t: float) -> None:
        if math.isfinite(t):
            self.heard[station] = max(self.heard.get(station, -math.inf), t)

    def allows(self, task_id: str, round_: int, owner: str, now: float) -> bool:
        """May the robot take a sub-task step of ``task_id`` now? False starts (or continues) a hold."""
        if self.hold is not None and self.hold != (task_id, round_):
            self.hold = None  # a hold belongs to one task and round: the robot holds another one now
        if self.hold is not None:
            return False
        last = self.heard.setdefault(owner, now)  # a task from an owner never heard: the lease starts now
        if now - last <= self.lease_s:
            return True
        self.hold, self.hold_t, self._reported_at = (task_id, round_), now, -math.inf
        self.holds += 1
        log.warning("lease: holding %s round %d at t=%.2f: no word from %s since t=%.2f (more than %g s); no "
                    "sub-task step until it answers", task_id, round_, now, owner, last, self.lease_s)  # fmt: skip
        return False

    def report_due(self, now: float) -> bool:
        """On hold: time to report the progress to the owner again (at once, then every ``report_s``)."""
        if self.hold is None or now - self._reported_at < self.report_s:
            return False
        self._reported_at = now
        return True

    def answered(self, status: TaskStatus, owner: str, me: str, now: float) -> None:
        """The owner's ``TaskStatus``: a status of the task on hold ends the hold (resumed when it names
        this robot the holder at the held round or later; otherwise the executor drops the task)."""
        self.heard_from(owner, status.t)
        if self.hold is None or status.task_id != self.hold[0]:
            return
        mine = status.robot == me and status.state in HELD_STATES and status.round >= self.hold[1]
        if not mine and status.round < self.hold[1]:
            return  # an older round's status says nothing of ours
        log.warning("lease: %s answered for %s at t=%.2f: %s (%s, %s, round %d)", owner, status.task_id, now,
                    "resuming" if mine else "dropping", status.state.value, status.robot, status.round)  # fmt: skip
        self.hold = None
