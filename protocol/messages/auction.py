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


class AuctionAnnouncement(Message, kw_only=True):
    """An auctioneer offers a task; bids are due by ``deadline`` (simulated seconds)."""

    auction_id: TaskId
    round: Count
    auctioneer: Id
    task: TaskHeader
    deadline: SimTime
    t: SimTime = 0.0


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
