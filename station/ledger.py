"""A station's task records and what it knows of who holds what: the auctioneer's book-keeping.

Every change of a record goes through ``Ledger._change``, which keeps the indexes (the tasks each robot
holds, the queued tasks) and queues the effect for the server: commit, then publish. ``Auctioneer``
(``station.auctioneer``) builds its rounds on it.
"""

from __future__ import annotations

import math

import msgspec

from protocol.messages import RobotInfo, SubTask, TaskState, TaskStatus

from .records import TaskEntry
from .rounds import AuctionConfig, Changed, Effect, Publish

#: Simulated seconds another station's word that it has tasks waiting counts without news from it.
STATION_TTL_S = 60.0
#: ... and its word that it is awarding a robot (an award is answered within about a second).
OFFER_TTL_S = 3.0


class Ledger:
    """The tasks of one station, the indexes over them, and the effects of their changes."""

    def __init__(self, station: str, config: AuctionConfig | None = None, entries: list[TaskEntry] = ()) -> None:
        self.station = station
        self.config = config or AuctionConfig()
        self.tasks: dict[str, TaskEntry] = {e.id: e for e in entries}
        #: robot -> ids of the tasks of ours it holds, oldest first: an index, kept by ``_change``.
        self._held_by: dict[str, list[str]] = {}
        for e in sorted(self.tasks.values(), key=lambda e: e.updated):
            if e.held and e.robot:
                self._held_by.setdefault(e.robot, []).append(e.id)
        #: Ids of the queued tasks: another index kept by ``_change``, so a bid costs no scan of all tasks.
        self._queued: set[str] = {e.id for e in self.tasks.values() if e.state == TaskState.QUEUED}
        #: Tasks not ours that another station, or the robot itself, reports a robot holding:
        #: robot -> {task id: when heard}. Owners repeat it, so a lost "completed" ages out.
        self.busy_elsewhere: dict[str, dict[str, float]] = {}
        #: robot -> when its plan last changed (it accepted a task): bids stamped before are stale.
        self.plan_changed: dict[str, float] = {}
        #: task id -> the robots' answers of its last round without a finite bid (``Round.answers``); kept
        #: until a robot takes the task, shown by ``btfleet tasks list`` (in memory: the next round refills it).
        self.answers: dict[str, str] = {}
        #: Other stations' tasks waiting for a robot (queued or auctioning), by station, from their owners'
        #: TaskStatus, and when each station was last heard: they share the robots with room with ours.
        self.waiting_elsewhere: dict[str, set[str]] = {}
        self._station_heard: dict[str, float] = {}
        #: Other stations' awards in flight: task id -> (the robot, when heard), from the owner's TaskStatus
        #: (auctioning, naming its candidate), until the owner's next status of it or ``OFFER_TTL_S``.
        self.offers: dict[str, tuple[str, float]] = {}
        self.now: float | None = None
        self._out: list[Effect] = []

    def take(self) -> list[Effect]:
        """The effects produced since the last call, in order."""
        out, self._out = self._out, []
        return out

    @property
    def t(self) -> float:
        return self.now if self.now is not None else 0.0

    def held_by(self, robot: str) -> list[TaskEntry]:
        """Every task of ours that ``robot`` holds, oldest first."""
        return [self.tasks[t] for t in self._held_by.get(robot, ())]

    def load(self, robot: str) -> int:
        """Tasks ``robot`` holds as far as we know: ours, and others' heard of recently."""
        heard = self.busy_elsewhere.get(robot, {})
        ttl = self.config.busy_ttl_s
        others = sum(1 for task, t in heard.items() if task not in self.tasks and self.t - t <= ttl)
        return len(self._held_by.get(robot, ())) + others

    def is_busy(self, robot: str) -> bool:
        """No room for another task (``robot_capacity``)."""
        return self.load(robot) >= max(1, self.config.robot_capacity)

    def _plan_changed_at(self, robot: str, t: float) -> None:
        self.plan_changed[robot] = max(self.plan_changed.get(robot, -math.inf), t)

    def _heard_owner(self, status: TaskStatus) -> None:
        """Another station's own word on one of its tasks: waiting for a robot or not, being awarded or not."""
        tasks = self.waiting_elsewhere.setdefault(status.station, set())
        if status.state in (TaskState.QUEUED, TaskState.AUCTIONING):
            tasks.add(status.task_id)
        else:
            tasks.discard(status.task_id)
        self._station_heard[status.station] = self.t
        if status.state == TaskState.AUCTIONING and status.robot:
            self.offers[status.task_id] = (status.robot, self.t)
            if len(self.offers) > 256:  # owners' next statuses were lost: forget the expired
                self.offers = {k: v for k, v in self.offers.items() if self.t - v[1] <= OFFER_TTL_S}
        else:
            self.offers.pop(status.task_id, None)

    def offered_elsewhere(self, robot: str) -> bool:
        """Another station is awarding ``robot`` a task now: it will most likely take that one."""
        return any(r == robot and self.t - t <= OFFER_TTL_S for r, t in self.offers.values())

    def stations_waiting(self) -> int:
        """Stations with tasks waiting for a robot, this one included: the others heard of in the last
        ``STATION_TTL_S`` (a station gone quiet stops counting)."""
        fresh = (s for s, tasks in self.waiting_elsewhere.items() if tasks)
        return 1 + sum(1 for s in fresh if self.t - self._station_heard.get(s, -math.inf) <= STATION_TTL_S)

    def _heard_holding(self, robot: str, task_id: str, holds: bool) -> None:
        """Somebody says ``robot`` holds (or no longer holds) a task not ours."""
        heard = self.busy_elsewhere.setdefault(robot, {})
        if holds:
            heard[task_id] = self.t
        else:
            heard.pop(task_id, None)

    def _heard_robot(self, info: RobotInfo) -> None:
        """What a robot says of itself: the task it is committed to and the one queued after it (a new pair
        is a new plan: its bids from before are stale)."""
        tasks = {t for t in (info.committed_task, getattr(info, "queued_task", None)) if t and t not in self.tasks}
        if set(self.busy_elsewhere.get(info.robot, {})) != tasks:
            self._plan_changed_at(info.robot, info.t)
        self.busy_elsewhere[info.robot] = dict.fromkeys(tasks, self.t)

    def _take_body(self, entry: TaskEntry, body: list[SubTask] | None) -> bool:
        """Adopt the robot's done flags (done stays done); True when more sub-tasks are done now."""
        if not body or len(body) != len(entry.task.body):
            return False
        merged = [
            msgspec.structs.replace(mine, done=True) if theirs.done and not mine.done else mine
            for mine, theirs in zip(entry.task.body, body, strict=True)
        ]
        done = sum(s.done for s in merged)
        if done == entry.done_subtasks:
            return False
        entry.task = msgspec.structs.replace(entry.task, body=merged)
        entry.done_subtasks, entry.progress = done, done / len(merged)
        return True

    def _stale(self, entry: TaskEntry) -> None:
        self._out.append(Publish(entry.status(self.station, self.t)))

    def _change(self, entry: TaskEntry, state: TaskState, reason: str) -> None:
        entry.state, entry.reason, entry.updated = state, reason, self.t
        for robot, held in list(self._held_by.items()):
            if entry.id in held and (robot != entry.robot or not entry.held):
                held.remove(entry.id)
                if not held:
                    del self._held_by[robot]
        if entry.held and entry.robot and entry.id not in self._held_by.get(entry.robot, ()):
            self._held_by.setdefault(entry.robot, []).append(entry.id)
        if entry.held:  # a robot took it: the answers of the rounds nobody took are history
            self.answers.pop(entry.id, None)
        if state == TaskState.QUEUED:
            self._queued.add(entry.id)
        else:
            self._queued.discard(entry.id)
        self._out.append(Changed(entry, reason, entry.status(self.station, self.t)))
