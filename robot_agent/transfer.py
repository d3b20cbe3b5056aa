"""TransferTask: a robot that cannot continue becomes the auctioneer of a new round of its task.

The round's task is the rest of the task: its start moved to where the robot is, done sub-tasks kept
done, and, when the robot carries a payload, a ``handover`` sub-task to meet it and the requirement
``handover`` (the ability to take a package from another robot, seed 3.2.1). The flow:

announce (round r+1) -> bids until the deadline or every live robot answered -> award to the lowest
finite BID (re-sent until acknowledged, then the next bidder) -> ``TaskTransfer`` with the task (re-sent
until ``TransferAck``) -> with a payload, wait until the taker reports the handover done -> free.

The owner station follows the round from the announcement and the taker's reports. A round with no
taker fails: TransferTask returns FAILURE (CallHelp says why) and tries a new round after ``retry_s``.
When the transfer starts, the leg under way is stored in the CID as ``transferred`` (``HandingOff``); the
end of the transfer (``HandedOver``, ``Release``) and a failed round (``NeedHelp``) are decisions returned for
the agent to apply.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import msgspec

from protocol import keys
from protocol.messages import (
    AuctionAnnouncement,
    Award,
    AwardAck,
    Bid,
    BidKind,
    Handover,
    HelpReason,
    Point,
    Task,
    TaskStatus,
    TaskTransfer,
    TransferAck,
)

from .bt import FAILURE, RUNNING, SUCCESS
from .context import Assignment, Outbox, RobotContext
from .decisions import Carry, Decision, HandedOver, HandingOff, NeedHelp, Outcome, Release

log = logging.getLogger("btfleet.robot.transfer")

HANDOVER = "handover"


@dataclass
class TransferConfig:
    bid_window_s: float = 2.0
    resend_s: float = 0.5
    award_attempts: int = 6
    transfer_attempts: int = 10
    handover_timeout_s: float = 120.0
    retry_s: float = 5.0


@dataclass
class _Round:
    auction_id: str
    round: int
    task: Task
    handover: bool
    deadline: float
    expected: frozenset[str]
    bids: dict[str, Bid] = field(default_factory=dict)
    ranking: list[tuple[float, str]] | None = None
    declined: set[str] = field(default_factory=set)
    winner: str | None = None
    phase: str = "collecting"  # collecting, awarding, sending, handing_over
    sent_at: float = -math.inf
    attempts: int = 0
    handover_index: int = -1
    acked_at: float = 0.0


class Transfer:
    """The TransferTask leaf's state; at most one round at a time."""

    def __init__(self, ctx: RobotContext, out: Outbox, config: TransferConfig | None = None) -> None:
        self.ctx = ctx
        self.out = out
        self.cfg = config or TransferConfig()
        self.round: _Round | None = None
        self.failed_until = -math.inf
        self.failures = 0
        self.transfers = 0
        self._last_failure = ""

    # The leaf -----------------------------------------------------------------------------------------
    def tick(self) -> Outcome:
        """One step of the round (opening one first): close, award, send, wait for the handover."""
        ag = self.ctx
        a = ag.assignment
        if a is None or a.task is None:
            return Outcome(FAILURE)
        out: list[Decision] = []
        if self.round is None:
            if ag.now < self.failed_until:
                return Outcome(FAILURE, (NeedHelp(HelpReason.TRANSFER_FAILED, self._last_failure),))
            out.append(self._open(a))
        r = self.round
        if r.phase == "collecting" and (ag.now >= r.deadline + ag.lag or (r.bids and r.expected <= set(r.bids))):
            out += self._close(r)
        if r.phase == "awarding" and ag.now - r.sent_at >= self.cfg.resend_s:
            if r.attempts >= self.cfg.award_attempts:
                r.declined.add(r.winner)
                out += self._next(r, f"no acknowledgement from {r.winner}")
            else:
                self._send_award(r)
        if r.phase == "sending" and ag.now - r.sent_at >= self.cfg.resend_s:
            if r.attempts >= self.cfg.transfer_attempts:
                out += self._fail(f"{r.winner} never confirmed the TaskTransfer")
            else:
                self._send_transfer(r)
        if r.phase == "handing_over" and ag.now - r.acked_at > self.cfg.handover_timeout_s:
            log.warning("%s: %s did not take the payload within %g s; freeing anyway", r.auction_id, r.winner,
                        self.cfg.handover_timeout_s)  # fmt: skip
            out += self._done(r)
        if self.round is None:
            handed = ag.transferred or any(isinstance(d, HandedOver) for d in out)
            return Outcome(SUCCESS if handed else FAILURE, tuple(out))
        return Outcome(RUNNING, tuple(out))

    def halt(self) -> None:
        """CanContinue holds again (e.g. charging while waiting): the round is abandoned, the task kept."""
        if self.round is not None and self.round.phase in ("collecting", "awarding"):
            log.info("%s: transfer abandoned, the robot can continue", self.round.auction_id)
            self.round = None

    # Opening and closing --------------------------------------------------------------------------------
    def remaining_task(self, task: Task, here: tuple[float, float], carrying: str | None) -> tuple[Task, bool, int]:
        """The rest of ``task`` for a new holder: start here, done stays done, a handover when carrying."""
        body = list(task.body)
        requirements = list(task.header.requirements)
        index = -1
        if carrying:
            index = next((k for k, s in enumerate(body) if not s.done), len(body))
            body.insert(index, Handover(from_robot=self.ctx.id, x=here[0], y=here[1], item=carrying))
            if HANDOVER not in requirements:
                requirements.append(HANDOVER)
        me = self.ctx.id
        header = msgspec.structs.replace(
            task.header,
            start=Point(x=here[0], y=here[1]),
            auctioneer=me,
            auctioneer_role="robot",
            reply_key=self.out.keys.any_speaker(keys.BID, subject=me),
            requirements=requirements,
        )
        return Task(header=header, body=body), bool(carrying), index

    def _open(self, a: Assignment) -> Decision:
        """Announce a new round of the rest of ``a``; the robot's leg under way ends here (``HandingOff``)."""
        ag = self.ctx
        n = a.round + 1 + self.failures
        task, handover, index = self.remaining_task(a.task, ag.position(), ag.carrying)
        auction_id = f"{a.task_id}/r{n}"
        expected = frozenset(r for r in ag.alive_robots if r != ag.id)
        self.round = _Round(auction_id, n, task, handover, ag.now + self.cfg.bid_window_s, expected,
                            handover_index=index)  # fmt: skip
        ann = AuctionAnnouncement(auction_id=auction_id, round=n, auctioneer=ag.id, task=task.header,
                                  deadline=self.round.deadline, t=ag.now)  # fmt: skip
        self.out.publish(keys.ANNOUNCE, ann)
        log.info("transferring %s in round %d (%d sub-tasks left%s)", a.task_id, n,
                 sum(not s.done for s in task.body), ", with handover" if handover else "")  # fmt: skip
        return HandingOff(f"cannot continue: {ag.continue_reason}")

    def _close(self, r: _Round) -> tuple[Decision, ...]:
        finite = [(b.value, b.robot) for b in r.bids.values() if b.kind == BidKind.BID and math.isfinite(b.value)]
        r.ranking = sorted(finite)
        return self._next(r, "")

    def _next(self, r: _Round, why: str) -> tuple[Decision, ...]:
        """Award the best bidder left, or fail the round."""
        for _value, robot in r.ranking or []:
            if robot not in r.declined and robot in self.ctx.alive_robots:
                r.winner, r.phase, r.attempts, r.sent_at = robot, "awarding", 0, -math.inf
                self._send_award(r)
                return ()
        answers = ", ".join(_answer(b) for b in r.bids.values()) or "no answer"
        return self._fail(f"round {r.round}: {why + '; ' if why else ''}{answers}")

    def _fail(self, why: str) -> tuple[Decision, ...]:
        log.warning("transfer failed: %s", why)
        self._last_failure = f"transfer failed: {why}"
        self.failures += 1
        self.failed_until = self.ctx.now + self.cfg.retry_s
        self.round = None
        return (NeedHelp(HelpReason.TRANSFER_FAILED, self._last_failure),)

    def _done(self, r: _Round) -> tuple[Decision, ...]:
        log.info("%s handed over to %s", r.auction_id, r.winner)
        self.transfers += 1
        self.failures = 0
        self.round = None
        carry = (Carry(None),) if r.handover else ()
        return (*carry, HandedOver(), Release(f"transferred to {r.winner}"))

    # Sending -----------------------------------------------------------------------------------------
    def _send_award(self, r: _Round) -> None:
        ag = self.ctx
        r.attempts += 1
        r.sent_at = ag.now
        fields = {"task": r.task} if "task" in Award.__struct_fields__ else {}
        value = r.bids[r.winner].value
        award = Award(auction_id=r.auction_id, round=r.round, task_id=r.task.header.id, robot=r.winner,
                      auctioneer=ag.id, value=value, attempt=r.attempts, t=ag.now, **fields)  # fmt: skip
        self.out.publish(keys.AWARD, award, subject=r.winner)

    def _send_transfer(self, r: _Round) -> None:
        ag = self.ctx
        r.attempts += 1
        r.sent_at = ag.now
        here = ag.position()
        msg = TaskTransfer(auction_id=r.auction_id, round=r.round, from_robot=ag.id, to_robot=r.winner, task=r.task,
                           handover_required=r.handover, handover_point=Point(x=here[0], y=here[1]) if r.handover
                           else None, t=ag.now)  # fmt: skip
        self.out.publish(keys.TRANSFER, msg, subject=r.winner)

    # Inbox -------------------------------------------------------------------------------------------
    def on_bid(self, bid: Bid) -> None:
        r = self.round
        if r is not None and r.phase == "collecting" and bid.auction_id == r.auction_id and bid.t <= r.deadline:
            r.bids.setdefault(bid.robot, bid)

    def on_ack(self, ack: AwardAck) -> tuple[Decision, ...]:
        r = self.round
        if r is None or r.phase != "awarding" or ack.auction_id != r.auction_id or ack.robot != r.winner:
            return ()
        if ack.accept:
            r.phase, r.attempts, r.sent_at = "sending", 0, -math.inf
            self._send_transfer(r)
            return ()
        r.declined.add(ack.robot)
        return self._next(r, f"{ack.robot} declined: {ack.reason}")

    def on_transfer_ack(self, ack: TransferAck) -> tuple[Decision, ...]:
        r = self.round
        if r is None or r.phase != "sending" or ack.auction_id != r.auction_id or ack.robot != r.winner:
            return ()
        if not ack.ok:
            r.declined.add(ack.robot)
            return self._next(r, f"{ack.robot} refused the transfer: {ack.reason}")
        r.acked_at = self.ctx.now
        if r.handover:
            r.phase = "handing_over"
            return ()
        return self._done(r)

    def on_status(self, status: TaskStatus, role: str, speaker: str) -> tuple[Decision, ...]:
        """The taker's reports: the payload changed hands once its handover sub-task is done."""
        r = self.round
        if r is None or r.phase != "handing_over" or role != "robot" or speaker != r.winner:
            return ()
        if status.round == r.round and status.done_subtasks > r.handover_index:
            return self._done(r)
        return ()


def _answer(bid: Bid) -> str:
    """One bidder's answer, for a help call's text: "r2 cannot (requires handover)", "r3 BID inf"."""
    if bid.kind == BidKind.CANNOT:
        return f"{bid.robot} cannot" + (f" ({bid.reason})" if bid.reason else "")
    return f"{bid.robot} BID {bid.value:.4g}"
