"""The station's own view of one task, one help call and one audit event.

The station that accepted a task owns this record (design note 4). The
auctioneer changes it in memory; the server writes every change to SQLite
before it publishes anything that depends on it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from protocol.messages import GoTo, Point, Task, TaskRecord, TaskState, TaskStatus

#: States in which a robot holds the task.
HELD = frozenset({TaskState.ASSIGNED, TaskState.UNDERWAY, TaskState.TRANSFERRING})
#: States a task never leaves.
TERMINAL = frozenset({TaskState.COMPLETED, TaskState.FAILED})


def round_id(task_id: str, round_: int) -> str:
    """The auction id of one round of a task: ``s1-0007/r2``."""
    return f"{task_id}/r{round_}"


@dataclass
class TaskEntry:
    """One task as its owner station knows it.

    ``robot`` is the holder in a held state, the robot being awarded while
    ``state`` is auctioning (``awarding``), and the last holder otherwise.
    ``round`` is the highest round the station knows of, its own or a robot's
    transfer round. ``not_before`` is the simulated time before which the task
    is not announced (release time, back-off).
    """

    task: Task
    seq: int
    state: TaskState = TaskState.QUEUED
    robot: str | None = None
    round: int = 0
    progress: float = 0.0
    done_subtasks: int = 0
    not_before: float = 0.0
    no_bid_rounds: int = 0
    awarding: bool = False
    created: float = 0.0
    updated: float = 0.0
    reason: str = ""
    client_ref: str = ""

    @property
    def id(self) -> str:
        return self.task.header.id

    @property
    def priority(self) -> int:
        return self.task.header.priority

    @property
    def held(self) -> bool:
        return self.state in HELD

    @property
    def terminal(self) -> bool:
        return self.state in TERMINAL

    def status(self, station: str, t: float) -> TaskStatus:
        return TaskStatus(
            task_id=self.id,
            state=self.state,
            station=station,
            robot=self.robot,
            progress=self.progress,
            done_subtasks=self.done_subtasks,
            round=self.round,
            t=t,
            reason=self.reason,
        )

    def record(self) -> TaskRecord:
        return TaskRecord(
            task=self.task,
            state=self.state,
            robot=self.robot,
            round=self.round,
            progress=self.progress,
            updated=self.updated,
            reason=self.reason,
        )

    def remaining_start(self) -> Point:
        """Where the rest of the task starts: the last finished GoTo, else the task's own start."""
        done_goto = [s for s in self.task.body if isinstance(s, GoTo) and s.done]
        if done_goto:
            return Point(x=done_goto[-1].x, y=done_goto[-1].y)
        return self.task.header.start


@dataclass
class Event:
    """One line of a task's audit trail, appended and never changed."""

    task_id: str
    t: float
    state: str
    robot: str | None = None
    round: int = 0
    progress: float = 0.0
    reason: str = ""
    id: int = 0


@dataclass
class HelpEntry:
    """A robot's help call as this station recorded it; repeated calls raise ``count``."""

    robot: str
    reason: str
    text: str = ""
    x: float = 0.0
    y: float = 0.0
    task_id: str | None = None
    first_t: float = 0.0
    last_t: float = 0.0
    count: int = 1
    resolved: bool = False
    id: int = 0


@dataclass
class DockState:
    """Who holds each dock (``None``: free) and who waits, in order."""

    holders: list[str | None] = field(default_factory=list)
    queue: list[str] = field(default_factory=list)
