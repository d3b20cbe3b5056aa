"""Auctions (dissertation 3.3.4): announcement, bid, award, acknowledgement and task transfer.

A transfer is a new round of the same task, so an award for an older round is
recognisably stale. "Cannot bid" is an explicit bid kind, not silence, so an
auction can close as soon as every live robot has answered.
"""

from __future__ import annotations

import enum
from typing import Annotated

import msgspec

from .common import Count, Id, Message, Percent, Point, Pose, SimTime, TaskId
from .task import Task, TaskHeader

#: A BID value: non-negative, and +infinity when the robot cannot do the task.
BidValue = Annotated[float, msgspec.Meta(ge=0)]


#: The planning inflation (m) of a robot of the default size: radius 0.25 m plus the planner's margin
#: (clearance 0.15 m + 0.05 m). Stations compute ``TaskLegs`` with it; a robot of another size plans itself.
DEFAULT_PLAN_INFLATION_M = 0.45


class PathLeg(msgspec.Struct, kw_only=True, array_like=True):
    """The CID's path inputs of one leg on the static map: length ``d`` (m) and segment count ``np``."""

    d: Annotated[float, msgspec.Meta(ge=0, le=1e9)]
    np: Annotated[int, msgspec.Meta(ge=0, le=2**31)]


class TaskLegs(msgspec.Struct, kw_only=True):
    """The task's own legs, computed once by its station on the static map (additive in protocol 1).

    ``task``: start to goal; ``home``: goal to the nearest station by path (``station``). None: no path.
    They hold for the map planned at ``resolution_m`` with obstacles grown by ``inflation_m``; a robot that
    plans otherwise ignores them and plans the legs itself.
    """

    task: PathLeg | None = None
    home: PathLeg | None = None
    station: str = ""
    inflation_m: Annotated[float, msgspec.Meta(ge=0, le=100)] = DEFAULT_PLAN_INFLATION_M
    resolution_m: Annotated[float, msgspec.Meta(gt=0, le=100)] = 0.1


class AuctionAnnouncement(Message, kw_only=True):
    """An auctioneer offers a task; bids are due by ``deadline`` (simulated seconds).

    ``legs`` (optional, additive): the task's start-to-goal and goal-to-station legs, so a robot plans only
    its own leg to the start (docs/protocol.md).
    """

    auction_id: TaskId
    round: Count
    auctioneer: Id
    task: TaskHeader
    deadline: SimTime
    t: SimTime = 0.0
    legs: TaskLegs | None = None


class BidKind(enum.StrEnum):
    BID = "bid"
    CANNOT = "cannot"


class Evaluation(msgspec.Struct, kw_only=True, array_like=True):
    """One CID evaluation: predicted time (minutes) and battery (%) for one leg."""

    dT: Annotated[float, msgspec.Meta(ge=0)]
    dB: Annotated[float, msgspec.Meta(ge=0)]


class Bid(Message, kw_only=True):
    """A robot's answer to an announcement.

    ``value`` is BID = dB x dT; +infinity when the battery would go negative or a
    requirement is unmet. ``evaluations`` holds the three legs: to the task start,
    the task itself, and from the goal to the nearest station.
    """

    auction_id: TaskId
    round: Count
    robot: Id
    kind: BidKind = BidKind.BID
    value: BidValue
    evaluations: list[Evaluation] = []
    pose: Pose
    battery_pct: Percent
    reason: str = ""
    t: SimTime = 0.0
    #: Minutes of the robot's current task still to go before this one could start (a bid for its queue,
    #: chained from that task's goal; ``value`` includes them): 0 for a free robot.
    dT_before_min: Annotated[float, msgspec.Meta(ge=0)] = 0.0


class Award(Message, kw_only=True):
    """The auctioneer gives the task of one round to one robot; re-sent until acknowledged."""

    auction_id: TaskId
    round: Count
    task_id: TaskId
    robot: Id
    auctioneer: Id
    value: BidValue = 0.0
    attempt: Count = 0
    t: SimTime = 0.0
    #: The whole task (header and body with done flags), so the winner needs no second request.
    task: Task | None = None


class AwardAck(Message, kw_only=True):
    """The robot's answer to an award: accept (it is now committed) or decline, with why."""

    auction_id: TaskId
    round: Count
    robot: Id
    accept: bool
    reason: str = ""
    t: SimTime = 0.0


class TaskTransfer(Message, kw_only=True):
    """The remaining task handed from the robot that cannot finish to the round's winner.

    Its start is where the old robot is; done sub-tasks stay done; a handover
    requirement is added when a payload changes hands.
    """

    auction_id: TaskId
    round: Count
    from_robot: Id
    to_robot: Id
    task: Task
    handover_required: bool = False
    handover_point: Point | None = None
    t: SimTime = 0.0


class TransferAck(Message, kw_only=True):
    """The new holder confirms it received the remaining task."""

    auction_id: TaskId
    round: Count
    robot: Id
    ok: bool = True
    reason: str = ""
    t: SimTime = 0.0
