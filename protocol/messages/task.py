"""Tasks (dissertation 3.3.1): a header that auctions read and a body of ordered sub-tasks.

A transferred task keeps its done sub-tasks, so the next robot continues
instead of starting again; its start moves to where the handover happens.
"""

from __future__ import annotations

import enum
from typing import Annotated

import msgspec

from .common import Capability, Count, Distance, Id, Message, Metres, Point, SimTime, TaskId


class SubTaskBase(msgspec.Struct, kw_only=True, tag_field="kind"):
    """One step of a task body; ``done`` is set by the robot that did it."""

    done: bool = False


class GoTo(SubTaskBase, tag="go_to"):
    """Drive to a point."""

    x: Metres
    y: Metres
    tolerance_m: Annotated[float, msgspec.Meta(gt=0, le=100)] = 0.3


class Pick(SubTaskBase, tag="pick"):
    """Pick up an item at the current position; the robot then carries a payload."""

    item: str = "payload"
    duration_s: Annotated[float, msgspec.Meta(ge=0, le=3600)] = 5.0


class Drop(SubTaskBase, tag="drop"):
    """Put the carried item down at the current position."""

    item: str = "payload"
    duration_s: Annotated[float, msgspec.Meta(ge=0, le=3600)] = 5.0


class Wait(SubTaskBase, tag="wait"):
    """Stay in place for a while (simulated seconds)."""

    duration_s: Annotated[float, msgspec.Meta(ge=0, le=86400)]


class Handover(SubTaskBase, tag="handover"):
    """Receive a payload from the robot that transferred this task, at a meeting point."""

    from_robot: Id
    x: Metres
    y: Metres
    item: str = "payload"


SubTask = GoTo | Pick | Drop | Wait | Handover


class TaskHeader(msgspec.Struct, kw_only=True):
    """What an auction needs to know: who sells it, where it starts and ends, what it requires."""

    id: TaskId
    auctioneer: Id
    auctioneer_role: str = "station"
    #: Key expression the auctioneer listens on for bids (``btfleet/<fleet>/robot/*/bid/<auctioneer>``).
    reply_key: str = ""
    owner_station: Id = "s1"
    start: Point
    goal: Point
    requirements: list[Capability] = []
    priority: Annotated[int, msgspec.Meta(ge=0, le=1000)] = 0
    created: SimTime = 0.0
    #: Path length the auctioneer estimated, for monitors; bidders plan their own.
    estimated_length_m: Distance = 0.0


class Task(Message, kw_only=True):
    """A whole task: header plus the ordered sub-tasks of its body."""

    header: TaskHeader
    body: list[SubTask] = []


class TaskState(enum.StrEnum):
    """A task's life cycle, owned by the station that accepted it."""

    QUEUED = "queued"
    AUCTIONING = "auctioning"
    ASSIGNED = "assigned"
    UNDERWAY = "underway"
    TRANSFERRING = "transferring"
    COMPLETED = "completed"
    FAILED = "failed"


class TaskStatus(Message, kw_only=True):
    """A change in a task's state, published by its owner station or reported by its robot."""

    task_id: TaskId
    state: TaskState
    station: Id
    robot: Id | None = None
    #: Fraction of the sub-tasks done, 0..1.
    progress: Annotated[float, msgspec.Meta(ge=0, le=1)] = 0.0
    done_subtasks: Count = 0
    round: Count = 0
    t: SimTime = 0.0
    reason: str = ""


class TaskProgress(Message, kw_only=True):
    """A robot's report on the task it holds, sent to the owner station."""

    task_id: TaskId
    robot: Id
    round: Count = 0
    state: TaskState = TaskState.UNDERWAY
    #: The body with the done flags as the robot sees them.
    body: list[SubTask] = []
    dT_pred_min: Annotated[float, msgspec.Meta(ge=0)] = 0.0
    dB_pred_pct: Annotated[float, msgspec.Meta(ge=0)] = 0.0
    dT_actual_min: Annotated[float, msgspec.Meta(ge=0, le=1e9)] = 0.0
    dB_actual_pct: Annotated[float, msgspec.Meta(ge=-100, le=1000)] = 0.0
    distance_m: Distance = 0.0
    t: SimTime = 0.0
    reason: str = ""


class TaskSubmission(Message, kw_only=True):
    """A request to a station's intake queryable to accept a new task."""

    start: Point
    goal: Point
    requirements: list[Capability] = []
    priority: Annotated[int, msgspec.Meta(ge=0, le=1000)] = 0
    body: list[SubTask] = []
    release_time: SimTime = 0.0
    #: Optional client reference echoed back, so a retried submission is not accepted twice.
    client_ref: str = ""


class SubmitReply(Message, kw_only=True):
    """A station's answer to a submission: the new task id, or why it was refused."""

    ok: bool
    task_id: TaskId | None = None
    station: Id | None = None
    error: str = ""
    field: str = ""
    #: Accepted, but something the submitter should know (1.2): no live robot has a required capability.
    warning: str = ""


#: At most this many events in ``TaskRecord.history`` (the newest); ``btfleet tasks audit`` has them all.
HISTORY_MAX = 500


class TaskEvent(msgspec.Struct, kw_only=True, array_like=True):
    """One line of a task's audit trail (1.2): when, the state it entered, the robot, the round, and why."""

    t: SimTime
    state: TaskState
    robot: Id | None = None
    round: Count = 0
    reason: str = ""


class TaskRecord(msgspec.Struct, kw_only=True):
    """One task as its owner station knows it."""

    task: Task
    state: TaskState
    robot: Id | None = None
    round: Count = 0
    progress: Annotated[float, msgspec.Meta(ge=0, le=1)] = 0.0
    updated: SimTime = 0.0
    reason: str = ""
    #: The robots' answers of its last round without a finite bid, e.g. "r1, r2 CANNOT: unmet requirements:
    #: warp_drive" (1.2); empty once a robot bid for it.
    answers: str = ""
    #: Its audit trail, oldest first, when the query asked for it (``TaskQuery.history``, 1.2).
    history: Annotated[list[TaskEvent], msgspec.Meta(max_length=HISTORY_MAX)] = []


class TaskQuery(Message, kw_only=True):
    """Ask stations for their tasks: all of them, one id, or those in some states."""

    task_id: TaskId | None = None
    states: list[TaskState] = []
    #: Send each task's audit trail along (``TaskRecord.history``, 1.2): ``btfleet tasks show`` asks for it.
    history: bool = False


class TaskList(Message, kw_only=True):
    """A station's answer to a task query."""

    station: Id
    tasks: list[TaskRecord] = []
