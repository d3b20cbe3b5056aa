"""What the robot's skills may read, and what they may send: the narrow interface between them and the agent.

Every skill (bidder, executor, transfer, recharger, help signal) gets a ``RobotContext``: the robot's id,
the simulated time of the step, what it holds (``Assignment`` and the queued one), what it carries, why it
needs help in this tick and where its body is. It is read-only to them; only the agent writes it
(``RobotFacts`` is the one record of these facts). What a skill sends goes through an ``Outbox`` (the
robot's Zenoh node); what it decides about the robot's commitment it returns (``robot_agent.decisions``)
for the agent to apply. A skill never sees the agent, nor another skill.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Set
from dataclasses import dataclass, field
from typing import Any, Protocol

from protocol import keys
from protocol.messages import GoTo, Handover, HelpReason, Pose, RobotState, StationInfo, StationSite, Task

from .cid.bidding import BidResult

Point = tuple[float, float]
#: The rest of the current task's route (from the robot's position), and the length and segment count of
#: the path being followed on its first leg (None when it is not being followed).
RouteLeg = tuple[list[Point], tuple[float, int] | None]


@dataclass
class Assignment:
    """The robot's commitment: one task of one auction round, from its auctioneer, owned by a station.

    The executor marks its sub-tasks done as it goes (``task`` is replaced, never edited in place)."""

    auction_id: str
    round: int
    auctioneer: str
    auctioneer_role: str
    owner: str
    task: Task | None
    accepted_at: float
    bid: BidResult | None = None
    #: Waiting for the task body of a transfer (TaskTransfer) since this time.
    waiting_since: float = 0.0

    @property
    def task_id(self) -> str:
        return self.auction_id.rpartition("/r")[0] or self.auction_id

    def route_from(self, here: Point) -> list[Point]:
        """The points the rest of the task still visits, from ``here``, ending at the goal."""
        points = [here]
        if self.task is None:
            return points
        points += [(s.x, s.y) for s in self.task.body if isinstance(s, GoTo | Handover) and not s.done]
        goal = (self.task.header.goal.x, self.task.header.goal.y)
        if len(points) == 1 or math.dist(points[-1], goal) > 0.5:
            points.append(goal)
        return points


class Body(Protocol):
    """The platform's readings a skill uses (``robot_agent.platforms``); ``state`` is None before the first."""

    state: RobotState | None

    def pose(self) -> Pose: ...

    def battery_pct(self) -> float: ...

    def odometer_m(self) -> float: ...

    def docked(self) -> bool: ...


class Outbox(Protocol):
    """Publishing as this robot (``protocol.transport.Node``)."""

    @property
    def keys(self) -> keys.Keys: ...

    def publish(self, topic: keys.Topic, msg: Any, subject: str | None = None) -> None: ...


class RobotContext(Protocol):
    """The robot's state as a skill sees it: read-only."""

    @property
    def id(self) -> str: ...
    @property
    def now(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def tick_no(self) -> int: ...
    @property
    def lockstep(self) -> bool: ...
    @property
    def lag(self) -> float: ...
    @property
    def assignment(self) -> Assignment | None: ...
    @property
    def queued(self) -> Assignment | None: ...
    @property
    def carrying(self) -> str | None: ...
    @property
    def transferred(self) -> bool: ...
    @property
    def why(self) -> tuple[HelpReason, str] | None: ...
    @property
    def continue_reason(self) -> str: ...
    @property
    def gave_up(self) -> Mapping[str, float]: ...
    @property
    def alive_robots(self) -> Set[str]: ...
    @property
    def stations(self) -> Mapping[str, StationInfo]: ...
    @property
    def map_stations(self) -> list[StationSite]: ...
    @property
    def body(self) -> Body: ...

    def position(self) -> Point: ...
    def battery(self) -> float: ...
    def odometer(self) -> float: ...


@dataclass
class RobotFacts:
    """The one record of what the robot knows and holds; the agent writes it, skills read it (``RobotContext``)."""

    id: str
    body: Body
    #: Simulated time of the step being worked on, and its length.
    now: float = 0.0
    dt: float = 0.05
    lockstep: bool = False
    tick_no: int = 0
    #: How far decisions trail the clock (0 when free-running); auction deadlines wait this much longer.
    lag: float = 0.0
    assignment: Assignment | None = None
    #: The task won while committed, started after NotifyFinish (queue depth 1).
    queued: Assignment | None = None
    carrying: str | None = None
    #: The task was handed over in this tick (CommitmentChanged).
    transferred: bool = False
    #: Why the robot needs help in this tick (CallHelp says it), set by the check or skill that failed.
    why: tuple[HelpReason, str] | None = None
    #: The auction id of the task CanContinue gave up on (it stays given up), and why.
    cannot_continue: str | None = None
    continue_reason: str = ""
    #: Tasks this robot could not continue, and when: it bids CANNOT for them until it has recharged
    #: (else a bid made at the last task's speed wins the task back, and CanContinue gives it up again).
    gave_up: dict[str, float] = field(default_factory=dict)
    alive_robots: set[str] = field(default_factory=set)
    stations: dict[str, StationInfo] = field(default_factory=dict)
    map_stations: list[StationSite] = field(default_factory=list)

    def position(self) -> Point:
        p = self.body.pose()
        return p.x, p.y

    def battery(self) -> float:
        return self.body.battery_pct()

    def odometer(self) -> float:
        return self.body.odometer_m()
