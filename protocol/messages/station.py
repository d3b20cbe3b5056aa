"""Stations: their public info and the charging-dock reservation exchange."""

from __future__ import annotations

import enum
from typing import Annotated

import msgspec

from .common import Count, Id, Message, Point, Pose, SimTime

#: No robot drives within this of a dock it does not hold (``DockReservation.approach_m``): stations lay their
#: waiting spots out of it, robots plan around it.
DOCK_APPROACH_M = 1.0


class StationInfo(Message, kw_only=True):
    """A station's pose and free docks, published periodically and on change."""

    station: Id
    pose: Pose
    docks_total: Annotated[int, msgspec.Meta(ge=0, le=1000)]
    docks_free: Annotated[int, msgspec.Meta(ge=0, le=1000)]
    queued_tasks: Count = 0
    t: SimTime = 0.0
    #: Inputs the station refused since it started, by "<topic>: <reason>" (malformed, impersonation, ...).
    rejected: Annotated[dict[str, Count], msgspec.Meta(max_length=256)] = {}


class DockAction(enum.StrEnum):
    RESERVE = "reserve"
    RELEASE = "release"


class DockRequest(Message, kw_only=True):
    """A robot asks a station for a charging dock, or gives one back."""

    robot: Id
    station: Id
    action: DockAction = DockAction.RESERVE
    seq: Count = 0
    t: SimTime = 0.0
    #: The ``rseq`` of the station's last reservation this robot heard: the station re-sends until it is acked.
    acked: Count = 0


class DockGrant(enum.StrEnum):
    GRANTED = "granted"
    QUEUED = "queued"
    DENIED = "denied"
    RELEASED = "released"


class DockReservation(Message, kw_only=True):
    """The station's answer: a dock and where it is, a place in the queue, or a refusal."""

    robot: Id
    station: Id
    status: DockGrant
    dock: Annotated[int, msgspec.Meta(ge=0, le=1000)] | None = None
    position: Point | None = None
    queue_position: Count = 0
    seq: Count = 0
    reason: str = ""
    t: SimTime = 0.0
    #: Queued: the waiting spot to stand on (clear of the docks' approach) until a dock is granted.
    wait_at: Point | None = None
    #: The docks' approach: no robot drives within ``approach_m`` of a dock it does not hold.
    approach: Annotated[list[Point], msgspec.Meta(max_length=1000)] = []
    approach_m: Annotated[float, msgspec.Meta(ge=0, le=100)] = 0.0
    #: Rises with every change of this robot's reservation; re-sent until the robot's ``acked`` reaches it.
    rseq: Count = 0


class HelpQuery(Message, kw_only=True):
    """Ask stations for the help calls they recorded."""

    robot: Id | None = None


class HelpRecord(msgspec.Struct, kw_only=True):
    """A help call as a station recorded it."""

    robot: Id
    reason: str
    text: str = ""
    x: float = 0.0
    y: float = 0.0
    task_id: str | None = None
    t: SimTime = 0.0
    count: Count = 1
    resolved: bool = False


class HelpList(Message, kw_only=True):
    """A station's answer to a help query."""

    station: Id
    calls: list[HelpRecord] = []
