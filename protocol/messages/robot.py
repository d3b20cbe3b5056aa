"""What a robot and the world say about one robot: state, commands, registration, help.

The world is the platform (seed 3.2): it takes velocity commands and reports
pose, velocity and battery; the robot registers with it to get a body.
"""

from __future__ import annotations

import enum
from typing import Annotated

import msgspec

from .common import (
    Capability,
    Count,
    Distance,
    Finite,
    Id,
    Message,
    Metres,
    Percent,
    Point,
    Pose,
    SimTime,
    TaskId,
    Twist,
)


class Collisions(msgspec.Struct, kw_only=True):
    """Collision counts by what was hit."""

    wall: Count = 0
    robot: Count = 0
    obstacle: Count = 0
    #: ``obstacle`` split: contacts while the robot drove, and while it stood (something walked into it).
    obstacle_moving: Count = 0
    obstacle_stopped: Count = 0


class RangeScan(msgspec.Struct, kw_only=True):
    """A planar range scan; ray i points at ``angle_min + i * angle_increment`` (robot frame).

    Rays that hit nothing read ``range_max``.
    """

    angle_min: Finite = -3.14159
    angle_increment: Finite = 0.0
    range_max: Annotated[float, msgspec.Meta(gt=0, le=1000)] = 5.0
    ranges: Annotated[list[Annotated[float, msgspec.Meta(ge=0, le=1000)]], msgspec.Meta(max_length=4096)] = []


class RobotState(Message, kw_only=True):
    """The world's report on one robot at one step."""

    robot: Id
    pose: Pose
    velocity: Twist = msgspec.field(default_factory=Twist)
    battery_pct: Percent
    docked: bool = False
    dock_station: Id | None = None
    odometer_m: Distance = 0.0
    collisions: Collisions = msgspec.field(default_factory=Collisions)
    scan: RangeScan = msgspec.field(default_factory=RangeScan)
    #: True when the battery is empty and the robot cannot move.
    immobile: bool = False
    stamp: SimTime
    step: Count = 0


class VelocityCommand(Message, kw_only=True):
    """Linear and angular velocity for one robot, in m/s and rad/s."""

    robot: Id
    v: Finite
    w: Finite
    stamp: SimTime = 0.0
    seq: Count = 0


class RobotResume(msgspec.Struct, kw_only=True):
    """What a robot last heard from the world before it restarted: the restarted world respawns the body
    there and resumes simulated time after ``step`` (docs/reliability.md, "World restart")."""

    #: The ``Clock.epoch`` of the world the robot was registered with.
    epoch: Count = 0
    #: The last clock step and time the robot saw (0 if none).
    step: Count = 0
    t: SimTime = 0.0
    #: Its last state; None when it had none yet (it is still where it registered, with its first battery).
    pose: Pose | None = None
    battery_pct: Percent | None = None
    odometer_m: Distance = 0.0
    collisions: Collisions = msgspec.field(default_factory=Collisions)


class RobotRegistration(Message, kw_only=True):
    """A robot asks the world for a body with these limits."""

    robot: Id
    radius_m: Annotated[float, msgspec.Meta(gt=0, le=5)] = 0.25
    mass_kg: Annotated[float, msgspec.Meta(gt=0, le=10000)] = 20.0
    max_v: Annotated[float, msgspec.Meta(gt=0, le=10)] = 0.5
    max_w: Annotated[float, msgspec.Meta(gt=0, le=20)] = 1.5
    max_acc: Annotated[float, msgspec.Meta(gt=0, le=50)] = 0.5
    capabilities: list[Capability] = []
    #: Where to appear; None lets the world pick a free station dock or scenario spawn.
    spawn: Pose | None = None
    battery_capacity_wh: Annotated[float, msgspec.Meta(gt=0, le=1e6)] | None = None
    battery_health: Annotated[float, msgspec.Meta(gt=0, le=1)] | None = None
    initial_battery_pct: Percent | None = None
    #: Set when the robot registers again with a restarted world (a new ``Clock.epoch``): where it was.
    resume: RobotResume | None = None
    #: Unique to the registering process (e.g. ``<pid>-<start ns>``): the world refuses another process's
    #: registration of an id whose owner is live. Empty: not checked (older robots).
    instance: Annotated[str, msgspec.Meta(max_length=64)] = ""


class RegistrationReply(Message, kw_only=True):
    """The world's answer to a registration: where the body is, or why it was refused."""

    robot: Id
    accepted: bool
    spawn: Pose | None = None
    error: str = ""
    field: str = ""
    #: The world's incarnation (``Clock.epoch``); 0 from a world that does not say.
    epoch: Count = 0


class HelpReason(enum.StrEnum):
    """Why a robot calls for help (seed 3.2.1: it always says why)."""

    PERCEPTION = "perception"
    IMMOBILE = "immobile"
    BATTERY = "battery"
    CANNOT_RETURN = "cannot_return"
    TRANSFER_FAILED = "transfer_failed"
    STUCK = "stuck"
    OTHER = "other"


class HelpCall(Message, kw_only=True):
    """The recurrent help signal: robot, position and reason, re-sent with a rising ``seq``."""

    robot: Id
    pose: Pose
    reason: HelpReason
    text: str = ""
    task_id: TaskId | None = None
    battery_pct: Percent = 0.0
    seq: Count = 0
    t: SimTime = 0.0


class RobotInfo(Message, kw_only=True):
    """A robot's public description, published when it joins and on change."""

    robot: Id
    capabilities: list[Capability] = []
    max_v: Annotated[float, msgspec.Meta(gt=0, le=10)] = 0.5
    committed_task: TaskId | None = None
    cid_rows: Count = 0
    cid_trained_at: SimTime | None = None
    t: SimTime = 0.0
    #: Inputs the robot refused since it started, by "<topic>: <reason>" (malformed, impersonation, ...).
    rejected: Annotated[dict[str, Count], msgspec.Meta(max_length=256)] = {}
    #: The task it won while committed and starts after ``committed_task`` (queue depth 1).
    queued_task: TaskId | None = None


#: At most this many waypoints in one ``PlannedPath``.
PATH_MAX_POINTS = 512


class PlannedPath(Message, kw_only=True):
    """The path a robot is driving now, sent when its plan changes (a new goal, a replan, a stop).

    ``points`` is compact: ``[x0, y0, x1, y1, ...]`` in metres, from where the plan started to ``goal``.
    No points means the robot is not driving anywhere. ``seq`` rises with every plan of the robot.
    """

    robot: Id
    seq: Count
    t: SimTime
    goal: Point | None = None
    points: Annotated[list[Metres], msgspec.Meta(max_length=2 * PATH_MAX_POINTS)] = []


#: At most this many points of path ahead in one ``RobotIntent``.
INTENT_MAX_POINTS = 16


class RobotIntent(Message, kw_only=True):
    """Where a robot is, how it moves and where it goes next, for its neighbours' avoidance (a few Hz).

    ``path`` is compact, ``[x0, y0, x1, y1, ...]``: the next metres of the path it drives, from its position
    (none: it stands). ``priority`` is its right of way at narrow passages (the task's priority; below any
    task when it has none); between equals the lower id goes first. ``waiting``: it stands aside on purpose
    (queued for a dock, or giving way) and moves only when it is its turn.
    """

    robot: Id
    t: SimTime
    pose: Pose
    v: Finite = 0.0
    w: Finite = 0.0
    radius: Distance = 0.25
    path: Annotated[list[Metres], msgspec.Meta(max_length=2 * INTENT_MAX_POINTS)] = []
    priority: Annotated[int, msgspec.Meta(ge=-10, le=1000)] = 0
    waiting: bool = False
