"""The auctioneer's vocabulary: its settings (``AuctionConfig``), the effects it hands the server, one open
round (``Round``) and its counters."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from protocol.lease import LEASE_S, REAUCTION_MARGIN_S
from protocol.messages import AuctionAnnouncement, Award, Bid, BidKind, TaskStatus
from protocol.profiles import default as _profile

from .records import TaskEntry, round_id


@dataclass(frozen=True)
class AuctionConfig:
    """Auction timing in simulated seconds."""

    #: Longest a round collects bids (Open-RMF: a fixed 2 s window; here an upper bound).
    bid_window_s: float = 2.0
    #: Re-announce a round this often while some expected robot has not answered (loss).
    announce_retry_s: float = 0.5
    #: Re-send an unacknowledged award this often ...
    award_retry_s: float = 0.5
    #: ... this many times in all before the next bidder gets it.
    award_attempts: int = 10
    #: Back-off after a round without a finite bid: base x 2^(k-1), capped.
    backoff_base_s: float = 1.0
    backoff_max_s: float = 30.0
    #: Rounds that may run at once.
    max_parallel: int = 8
    #: Give a task up (failed) after this many rounds; 0 never gives up.
    max_rounds: int = 0
    #: Fail a task after this many "stuck" help calls on the way to the same point of it (0: never).
    stuck_limit: int = 3
    #: Fail a waiting task once no live robot has met its requirements for this long (0: never).
    unmet_deadline_s: float = 120.0
    #: How long another station's or a robot's word that a robot holds a task counts without a repeat.
    busy_ttl_s: float = 10.0
    #: After a restart, how long a holder may take to show up alive before its task is re-auctioned.
    recover_grace_s: float = 2.0
    #: Tasks a robot may hold at once: 1 under way + queue depth (robots queue one task: 2). 1 = one task.
    robot_capacity: int = _profile("robot_capacity")
    #: Award rounds that close in the same step jointly (False: each round on its own, in order; ``joint.py``).
    joint: bool = _profile("joint")
    #: A holder's tasks are re-auctioned only after it was silent this long (protocol/lease.py).
    holder_silence_s: float = LEASE_S + REAUCTION_MARGIN_S

    def backoff(self, no_bid_rounds: int) -> float:
        return min(self.backoff_base_s * 2 ** max(0, no_bid_rounds - 1), self.backoff_max_s)


# Effects -------------------------------------------------------------------------------------------
@dataclass
class Changed:
    """Commit this record and an audit event with ``reason``, then publish ``status``.

    ``status`` is the record as it was at the change; ``entry`` may have moved on since.
    """

    entry: TaskEntry
    reason: str
    status: TaskStatus


@dataclass
class Announce:
    msg: AuctionAnnouncement


@dataclass
class SendAward:
    msg: Award


@dataclass
class Publish:
    """Publish a TaskStatus without a change: the authoritative answer to a stale report."""

    msg: TaskStatus


Effect = Changed | Announce | SendAward | Publish


@dataclass
class Round:
    """One open round of one task: bids while collecting, then the award to one candidate at a time."""

    task_id: str
    round: int
    deadline: float
    announcement: AuctionAnnouncement | None = None
    expected: frozenset[str] = frozenset()
    bids: dict[str, Bid] = field(default_factory=dict)
    last_announce: float = 0.0
    #: Finite bids as (value, robot), best first, once the round closed.
    ranking: list[tuple[float, str]] | None = None
    declined: set[str] = field(default_factory=set)
    candidate: str | None = None
    value: float = 0.0
    attempts: int = 0
    last_sent: float = -math.inf

    @property
    def id(self) -> str:
        return round_id(self.task_id, self.round)

    @property
    def collecting(self) -> bool:
        return self.ranking is None

    def valid_bids(self, plan_changed: dict[str, float]) -> list[tuple[float, str]]:
        """Finite bids as (value, robot), best first, without those made before the bidder's plan changed."""
        finite = [b for b in self.bids.values() if b.kind == BidKind.BID and math.isfinite(b.value)]
        return sorted((b.value, b.robot) for b in finite if b.t > plan_changed.get(b.robot, -math.inf))

    def had_finite_bids(self) -> bool:
        """Some robot bid a finite BID (all of them stale, when none is valid)."""
        return any(b.kind == BidKind.BID and math.isfinite(b.value) for b in self.bids.values())

    def answers(self) -> str:
        """The robots' answers without a finite BID, robots grouped by reason: ``r1, r2 CANNOT: unmet
        requirements: lift; r3 CANNOT: battery`` (what ``btfleet tasks list`` shows of a round nobody took)."""
        by_reason: dict[str, list[str]] = {}
        for b in sorted(self.bids.values(), key=lambda b: b.robot):
            if b.kind == BidKind.CANNOT or not math.isfinite(b.value):
                by_reason.setdefault(b.reason or "no reason given", []).append(b.robot)
        return "; ".join(f"{', '.join(robots)} CANNOT: {why}" for why, robots in by_reason.items())


@dataclass
class Counters:
    rounds: int = 0
    awards_sent: int = 0
    late_bids: int = 0
    stale_acks: int = 0
    stale_reports: int = 0
    declines: int = 0
    no_ack: int = 0
    #: Robots' reports on tasks this station does not have.
    unknown_reports: int = 0


def parse_round(auction_id: str) -> tuple[str, int] | None:
    """``s1-0007/r2`` -> (``s1-0007``, 2); None for anything else."""
    task_id, sep, rnd = auction_id.rpartition("/r")
    if not sep or not rnd.isdigit():
        return None
    return task_id, int(rnd)
