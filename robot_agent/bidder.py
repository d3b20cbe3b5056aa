"""The bidder (the seed's lost Algorithm 10, built the obvious way): answer every announcement, take one award.

Announcements and awards are queued as they are drained from the inbox and decided in the step:

* ``negotiate`` (the NegotiateTask leaf, ticked only while the robot is free) answers each new
  announcement with its BID from the CID (three chained evaluations), or an explicit CANNOT bid
  with the reason when the BID is infinite; it accepts the first acceptable award, acknowledges it
  and commits, and declines the others.
Both return what they accepted (``Commit``, ``Enqueue``) for the agent to apply; within one call the bidder
counts its own acceptances, so a second award of the same step sees the first one taken.

* ``flush`` (after every tick) answers what NegotiateTask did not see this tick, because the robot is
  committed or calling for help: CANNOT bids and declined awards, each with its reason. A committed robot
  with an empty queue (queue depth 1, like Open-RMF's task queues) instead bids for a station's task to
  do next: its BID chains from the current task's goal with the battery predicted there, and dT includes
  the rest of the current task. It accepts such an award into its queue only if that bid was made with
  the plan it has now; the queued task starts after NotifyFinish.

A repeated announcement or award gets the same answer as before, so lost messages are harmless.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from protocol import keys, profiles
from protocol.messages import AuctionAnnouncement, Award, AwardAck, Bid, BidKind, GoTo, Pose, Task

from .bt import SUCCESS
from .cid.bidding import BidResult
from .context import Assignment, Outbox, RobotContext, RouteLeg
from .decisions import Commit, Decision, Enqueue, Outcome
from .robot_cid import RobotCID

log = logging.getLogger("btfleet.robot.bidder")

#: Announcements remembered (for repeats) before the oldest are forgotten.
MEMORY = 512
#: Simulated seconds a free robot may hold an award back while a round it bid better for is open (the
#: default profile's ``award_hold_s``; the seed takes the first acceptable award).
HOLD_S = float(profiles.default("award_hold_s"))


@dataclass
class _Held:
    """What the robot holds while the bidder decides: the context's, plus what it accepted in this call."""

    assignment: Assignment | None
    queued: Assignment | None
    won: list[Decision]


class Bidder:
    """Answers announcements with bids and awards with acknowledgements; one instance per robot.

    ``speed`` is the V of the bid-time CanContinue gate (None: no gate, the seed profile), ``route_leg`` the
    rest of the current task's route and the path being followed on it, ``keep_alive`` the lockstep
    Keep-alive between the parts of a long step, ``hold_s`` how long an award may be held back (``HOLD_S``).
    """

    def __init__(self, ctx: RobotContext, cid: RobotCID, out: Outbox, *, speed: Callable[[], float | None],
                 route_leg: Callable[[], RouteLeg], keep_alive: Callable[[], object],
                 hold_s: float = HOLD_S) -> None:  # fmt: skip
        self.ctx = ctx
        self.cid = cid
        self.out = out
        self.speed = speed
        self.hold_s = hold_s
        self.route_leg = route_leg
        self.keep_alive = keep_alive
        self.pending: list[tuple[AuctionAnnouncement, str]] = []
        self.awards: list[Award] = []
        #: auction id -> (announcement, our Bid, the CID result, the task the bid was chained after or None)
        self.answered: dict[str, tuple[AuctionAnnouncement, Bid, BidResult | None, str | None]] = {}
        #: auction id -> (accepted, reason)
        self.decided: dict[str, tuple[bool, str]] = {}
        #: auction id -> when its award first came (an award held back waits at most HOLD_S)
        self._award_seen: dict[str, float] = {}
        #: The tick NegotiateTask last ran in: its awards held back then wait for a later tick, not ``flush``.
        self._negotiated_in = -1
        self.bids_sent = 0

    # Inbox -----------------------------------------------------------------------------------------
    def on_announce(self, ann: AuctionAnnouncement, role: str) -> None:
        if ann.auctioneer == self.ctx.id:
            return
        self.pending.append((ann, role))

    def on_award(self, award: Award) -> None:
        if award.robot == self.ctx.id:
            self.awards.append(award)

    # NegotiateTask -----------------------------------------------------------------------------------
    def negotiate(self) -> Outcome:
        """Bid on what was announced, take the best acceptable award. Always SUCCESS (seed 3.2.1).

        An award is held back (not answered) for up to ``hold_s`` while a round we bid better for is still
        open: stations close a step or two apart, and the robot should take its best task, not the first.
        """
        self._negotiated_in = self.ctx.tick_no
        anns = self._take_announcements()
        # Announcements without their task's legs (a robot's transfer): ready the fields the planner will want.
        self.cid.prefetch([(a.task.start.x, a.task.start.y) for a, _role in anns
                           if a.auction_id not in self.answered and a.legs is None])  # fmt: skip
        for ann, _role in anns:
            self._answer(ann, None)
        held = self._held()
        kept = []
        for award in self._take_awards():
            if held.assignment is None and self._better_pending(award):
                kept.append(award)
            else:
                self._decide(award, None, held)
        self.awards = kept + self.awards
        return Outcome(SUCCESS, tuple(held.won))

    def _held(self) -> _Held:
        return _Held(self.ctx.assignment, self.ctx.queued, [])

    def _better_pending(self, award: Award) -> bool:
        ag = self.ctx
        first = self._award_seen.setdefault(award.auction_id, ag.now)
        if award.auction_id in self.decided or ag.now - first >= self.hold_s:
            return False
        mine = self._our_value(award)
        for aid, (ann, bid, _result, basis) in reversed(self.answered.items()):
            if ann.deadline + self.hold_s < ag.now:
                break  # older rounds are closed (announcements are answered in order)
            other = aid != award.auction_id and aid not in self.decided and basis is None
            if other and bid.kind == BidKind.BID and self._key(bid) < mine:
                return True
        return False

    def flush(self, why: str, helping: bool = False, queue_open: bool = False) -> Outcome:
        """Answer what the tree did not negotiate this tick: CANNOT bids and declines with ``why``.

        ``queue_open``: committed to a task it can finish, with room in its queue, so it bids for a station's
        next task after the current one. While calling for help the robot stays silent to announcements:
        stations take any bid as a sign that it works again (docs/station.md, robot flow 8). Awards are
        still declined. In the tick the robot handed its task over, everything waits for the next tick's
        NegotiateTask (a CANNOT now would be its answer to every repeat of the announcement).
        """
        if self.ctx.transferred and not helping:
            return Outcome(SUCCESS)  # handed over in this tick (CommitmentChanged): the next NegotiateTask answers
        queue = queue_open and not helping
        for ann, role in self._take_announcements():
            if queue and role == "station":
                self._answer(ann, None, after=self.ctx.assignment)
            elif not helping:
                self._answer(ann, why)
        held = self._held()
        # After this tick's NegotiateTask the awards left are the ones it held back: declining them here
        # ("not negotiating now") would undo the hold and send the station to its next bidder.
        for award in self._take_awards() if self._negotiated_in != self.ctx.tick_no else ():
            self._decide(award, None if queue and self._chained_on_current(award, held) else why, held)
        return Outcome(SUCCESS, tuple(held.won))

    def _chained_on_current(self, award: Award, held: _Held) -> bool:
        seen = self.answered.get(award.auction_id)
        a = held.assignment
        return seen is not None and a is not None and seen[3] == a.auction_id and seen[1].kind == BidKind.BID

    def _take_announcements(self):
        out, self.pending = self.pending, []
        return out

    def _take_awards(self):
        """This step's awards, the one we bid least for first: with several stations awarding at once, the
        robot takes its best one rather than whichever arrived first."""
        out, self.awards = self.awards, []
        return sorted(out, key=self._our_value)

    def _our_value(self, award: Award) -> tuple[float, float]:
        seen = self.answered.get(award.auction_id)
        return self._key(seen[1]) if seen is not None else (math.inf, math.inf)

    @staticmethod
    def _key(bid: Bid) -> tuple[float, float]:
        """When we would reach the task's start (as stations rank joint rounds), then the BID."""
        reach = bid.dT_before_min + bid.evaluations[0].dT if bid.evaluations else bid.value
        return (reach, bid.value)

    # Bids -------------------------------------------------------------------------------------------
    def _answer(self, ann: AuctionAnnouncement, busy: str | None, after=None) -> None:
        """Bid from the pose (free), chained ``after`` the current assignment (queueing), or CANNOT (``busy``)."""
        ag = self.ctx
        before = self.answered.get(ann.auction_id)
        basis = after.auction_id if after is not None else None
        if before is not None and ((busy is None and before[3] == basis) or before[1].kind == BidKind.CANNOT):
            self._send(ann, before[1])  # a repeated announcement: the same answer
            return
        if ag.now > ann.deadline:
            log.debug("ignoring %s: its deadline %.2f has passed", ann.auction_id, ann.deadline)
            return
        pose = ag.body.pose()
        battery = ag.battery()
        result = None
        h = ann.task
        start, goal = (h.start.x, h.start.y), (h.goal.x, h.goal.y)
        before = 0.0
        if busy is None and h.id in ag.gave_up:
            busy = f"gave {h.id} up at {ag.gave_up[h.id]:g} s (could not continue it) and has not recharged since"
        if busy is not None:
            value, kind, reason, evaluations = math.inf, BidKind.CANNOT, busy, []
        else:
            if after is not None:
                route, first = self.route_leg()
                result = self.cid.bid_after(route, battery, start, goal, h.requirements, first, self.speed(),
                                            legs=ann.legs)  # fmt: skip
            else:
                result = self.cid.bid((pose.x, pose.y), battery, start, goal, h.requirements, self.speed(), ann.legs)
            value, kind, reason = result.value, result.kind, result.reason
            evaluations = result.evaluations if result.legs and math.isfinite(result.dB) else []
            if evaluations:
                rest = result.dT - sum(leg.dT for leg in result.legs)
                before = max(rest, 0.0) if math.isfinite(rest) else 0.0
        bid = Bid(
            auction_id=ann.auction_id,
            round=ann.round,
            robot=ag.id,
            kind=kind,
            value=value,
            evaluations=evaluations,
            pose=Pose(x=pose.x, y=pose.y, theta=pose.theta),
            battery_pct=battery,
            reason=reason,
            t=ag.now,
            dT_before_min=before,
        )
        self.answered[ann.auction_id] = (ann, bid, result, basis)
        while len(self.answered) > MEMORY:
            self.answered.pop(next(iter(self.answered)))
        log.info("%s: %s %s%s", ann.auction_id, "BID" if kind == BidKind.BID else "CANNOT",
                 f"{value:.4g}" if math.isfinite(value) else reason, f" after {basis}" if basis else "")  # fmt: skip
        self._send(ann, bid)

    def _send(self, ann: AuctionAnnouncement, bid: Bid) -> None:
        self.out.publish(keys.BID, bid, subject=ann.auctioneer)
        self.bids_sent += 1
        self.keep_alive()  # a burst of bids can outlast the world's patience with a silent robot

    # Awards -----------------------------------------------------------------------------------------
    def _decide(self, award: Award, busy: str | None, held: _Held) -> None:
        """Accept (into ``held``) or decline ``award``, and acknowledge it; a repeat gets the same answer."""
        before = self.decided.get(award.auction_id)
        a = held.assignment
        if before is not None:
            q = held.queued
            still = before[0] and any(x is not None and x.auction_id == award.auction_id for x in (a, q))
            self._ack(award, still, before[1] if not still else "")
            return
        why = self._refusal(award, busy, held)
        accept = why is None
        self.decided[award.auction_id] = (accept, why or "")
        self._award_seen.pop(award.auction_id, None)
        while len(self.decided) > MEMORY:
            self.decided.pop(next(iter(self.decided)))
        if accept and a is not None:
            held.queued = self._assignment(award)
            held.won.append(Enqueue(held.queued))
            log.info("won %s (BID %.4g), queued after %s", award.auction_id, award.value, a.task_id)
        elif accept:
            held.assignment = self._assignment(award)
            held.won.append(Commit(held.assignment))
            log.info("won %s (BID %.4g)", award.auction_id, award.value)
        else:
            log.info("declined %s: %s", award.auction_id, why)
        self._ack(award, accept, why or "")

    def _refusal(self, award: Award, busy: str | None, held: _Held) -> str | None:
        if busy is not None:
            return busy
        seen = self.answered.get(award.auction_id)
        a, q = held.assignment, held.queued
        if a is not None and q is not None:
            return f"already committed to {a.task_id} and {q.task_id}"
        if a is not None and not self._chained_on_current(award, held):
            return f"already committed to {a.task_id} (the bid was not made after it)"
        if seen is not None and seen[1].kind == BidKind.CANNOT:
            return f"bid CANNOT for it: {seen[1].reason}"
        return None

    def _assignment(self, award: Award) -> Assignment:
        ag = self.ctx
        seen = self.answered.get(award.auction_id)
        ann = seen[0] if seen else None
        task = getattr(award, "task", None)  # stations send the task with the award
        role = ann.task.auctioneer_role if ann else "station"
        if task is None and ann is not None and role != "robot":
            h = ann.task
            task = Task(header=h, body=[GoTo(x=h.start.x, y=h.start.y), GoTo(x=h.goal.x, y=h.goal.y)])
        owner = task.header.owner_station if task else (ann.task.owner_station if ann else award.auctioneer)
        return Assignment(
            auction_id=award.auction_id,
            round=award.round,
            auctioneer=award.auctioneer,
            auctioneer_role=role,
            owner=owner,
            task=task,
            accepted_at=ag.now,
            bid=seen[2] if seen else None,
            waiting_since=ag.now,
        )

    def _ack(self, award: Award, accept: bool, reason: str) -> None:
        ag = self.ctx
        ack = AwardAck(auction_id=award.auction_id, round=award.round, robot=ag.id, accept=accept, reason=reason,
                       t=ag.now)  # fmt: skip
        self.out.publish(keys.AWARD_ACK, ack, subject=award.auctioneer)
