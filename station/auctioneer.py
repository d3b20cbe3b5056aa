"""The station's auctioneer: a deterministic state machine over simulated time (the dissertation's lost Algorithm 9).

It does no I/O and reads no clock. The server feeds it events in inbox order
(clock ticks, submissions, bids, acknowledgements, liveliness, what other
stations and robots say) and takes the effects it produced: records to commit,
then messages to publish. Same events in, same effects out.

Rules (docs/station.md has the full story):

- Queued tasks are announced priority first, then FIFO; up to ``max_parallel`` rounds run at once.
- A round collects bids until its deadline, or closes early once every live robot with room answered.
- Queued tasks are not announced while every live robot is full (or none is alive): the first one with room
  hears at once, without back-off. A robot calling for help is not full: its bid says it works again.
- Rounds that close in the same step are awarded jointly (``joint``): within a task by BID, across tasks the
  candidate that reaches its task's start soonest first, one award per robot at a time; the seed profile
  (``joint`` off) awards each on its own. With one round, the lowest finite BID wins; ties go to the lower
  robot id. Late bids and bids for another round are
  ignored; a bid made before the robot's plan changed (it accepted a task since) is stale and not used.
- A round whose bidders all went to other rounds, or whose bids were all stale, is announced again at once
  (no back-off), once this station's awards in flight are answered, so the robots bid from their new plans.
- The award is re-sent until acknowledged; a decline or no acknowledgement moves to the next bidder; with
  none left, the task is queued again. No finite bid: queued again with exponential back-off, never dropped.
- A robot holds at most ``robot_capacity`` tasks (default 2: the one under way and one queued after it, whose
  BID the robot chains from the first one's goal): the station never awards a robot that it, another station
  or the robot itself reports as holding that many, nor one it is already awarding; a full robot declines.
- A transfer is a round run by the holding robot; the station follows it from what robots publish and keeps
  the record. A report for an older round is stale and answered with the authoritative TaskStatus.
- Partitions (protocol/lease.py): a holder's tasks are re-auctioned only once it has been silent for the lease
  plus a margin (``hearing``), also when its liveliness token went; an accept or report of a round older than
  the task's latest never takes or completes it.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator

import msgspec

from protocol.messages import (
    AuctionAnnouncement,
    Award,
    AwardAck,
    Bid,
    RobotInfo,
    TaskHeader,
    TaskLegs,
    TaskProgress,
    TaskState,
    TaskStatus,
)

from . import joint
from .hearing import Hearing
from .records import HELD, TaskEntry, round_id
from .reports import Reports
from .rounds import Announce, AuctionConfig, Counters, Round, SendAward, parse_round


class Auctioneer(Reports):
    """All tasks of one station and their open rounds; see the module docstring for the rules."""

    def __init__(self, station: str, config: AuctionConfig | None = None, entries: list[TaskEntry] = ()) -> None:
        super().__init__(station, config, entries)
        self.rounds: dict[str, Round] = {}
        self.alive: set[str] = set()
        #: Tasks that lost a joint round: announced again once no award of ours is in flight.
        self._rematch: set[str] = set()
        #: Robots calling for help: not expected to bid, never awarded.
        self.distressed: set[str] = set()
        #: Lockstep: inputs are acted on this long after their stamp, so deadlines wait as long.
        self.lag = 0.0
        #: Holders not yet seen alive after a restart, and until when they may appear.
        self.unconfirmed: set[str] = set()
        self.grace_until: float | None = None
        self.counters = Counters()
        #: When each robot was last heard: a silent holder's tasks wait for the lease and margin.
        self.hearing = Hearing(self.config.holder_silence_s)
        #: Inside ``batch()``: events are taken in, decisions wait for the end of the batch.
        self._batching = 0
        #: The task's own legs for its announcements, once the map is known (``station.legs``).
        self.legs: Callable[[TaskHeader], TaskLegs] | None = None

    # Reading -----------------------------------------------------------------------------------------
    def queued(self) -> int:
        """Tasks waiting for a robot: queued, or in an open round."""
        return len(self._queued) + len(self.rounds)

    @contextlib.contextmanager
    def batch(self) -> Iterator[None]:
        """Take in several events (a step's inputs) before deciding: rounds they complete close jointly."""
        self._batching += 1
        try:
            yield
        finally:
            self._batching -= 1
            if not self._batching:
                self._pump()

    # Events ------------------------------------------------------------------------------------------
    def advance(self, t: float) -> None:
        """Move simulated time to ``t`` without deciding anything yet (inputs of the step come first)."""
        self.now = max(t, self.now) if self.now is not None else t

    def clock(self, t: float) -> None:
        """Simulated time moved to ``t``: close due rounds, re-send awards, announce due tasks."""
        self.now = max(t, self.now) if self.now is not None else t
        if self.unconfirmed and self.grace_until is None:
            self.grace_until = self.now + self.config.recover_grace_s
        self._pump()

    def submitted(self, entry: TaskEntry) -> None:
        """A task the store has just committed."""
        self.tasks[entry.id] = entry
        if entry.state == TaskState.QUEUED:
            self._queued.add(entry.id)
        self._pump()

    def robot_alive(self, robot: str) -> None:
        """A robot joined: open rounds wait for its answer too (robots join one by one at the start)."""
        self.alive.add(robot)
        self.unconfirmed.discard(robot)
        if self._room(robot):
            for rnd in self.rounds.values():
                if rnd.collecting:
                    rnd.expected |= {robot}
        self._pump()

    def robot_lost(self, robot: str, why: str = "liveliness lost") -> None:
        """The robot vanished: what it was being awarded goes on to the next bidder now; what it holds is
        re-auctioned from its last reported progress once it has been silent for the lease and margin
        (``Hearing``): cut off, it may still be driving until its own lease runs out."""
        self.alive.discard(robot)
        self.busy_elsewhere.pop(robot, None)
        self.distressed.discard(robot)
        if self.hearing.due(robot, self.t):
            for entry in list(self.tasks.values()):
                if entry.held and entry.robot == robot:
                    self._requeue_remaining(entry, f"robot {robot} {why}")
        elif robot in self._held_by:
            self.hearing.lost[robot] = f"robot {robot} {why}"
        self._drop_candidate(robot, why)
        self._pump()

    def robot_in_distress(self, robot: str, task_id: str | None, why: str) -> None:
        """A help call: the robot's task (ours) is given to another robot."""
        self.distressed.add(robot)
        for entry in self.held_by(robot):  # the task it works on and the one queued after it
            self._requeue_remaining(entry, f"robot {robot} called for help: {why}")
        self._drop_candidate(robot, "called for help")
        self._pump()

    def give_up(self, task_id: str, why: str) -> None:
        """End a task of ours that cannot be done (``station.deadlines``): failed, with ``why``."""
        entry = self.tasks.get(task_id)
        if entry is not None and not entry.terminal:
            self.rounds.pop(task_id, None)
            entry.awarding = False
            self._change(entry, TaskState.FAILED, why)
            self._pump()

    def _drop_candidate(self, robot: str, why: str) -> None:
        """Rounds being awarded to ``robot`` go to their next bidder."""
        for rnd in list(self.rounds.values()):
            if rnd.candidate == robot:
                rnd.declined.add(robot)
                self._award_next(rnd, f"candidate {robot} {why}")

    def bid(self, bid: Bid) -> None:
        self.hearing.heard(bid.robot, bid.t)
        self.distressed.discard(bid.robot)
        parsed = parse_round(bid.auction_id)
        rnd = self.rounds.get(parsed[0]) if parsed else None
        if rnd is None or parsed[1] != rnd.round or bid.round != rnd.round or not rnd.collecting:
            self.counters.late_bids += 1
            return
        if bid.t > rnd.deadline:  # stamped after the deadline: late even if it arrived in time
            self.counters.late_bids += 1
            return
        rnd.bids.setdefault(bid.robot, bid)
        self._pump()

    def ack(self, ack: AwardAck) -> None:
        self.hearing.heard(ack.robot, ack.t)
        parsed = parse_round(ack.auction_id)
        entry = self.tasks.get(parsed[0]) if parsed else None
        if entry is None or parsed[1] != ack.round:
            self.counters.stale_acks += 1
            return
        if entry.terminal:  # a repeated acknowledgement arriving after the end
            self.counters.stale_acks += 1
            return
        rnd = self.rounds.get(entry.id)
        if rnd is not None and rnd.round == ack.round and rnd.candidate == ack.robot and not rnd.collecting:
            if ack.accept:
                self._plan_changed_at(ack.robot, ack.t)
                self._assigned(entry, rnd, ack.robot)
            else:
                self.counters.declines += 1
                rnd.declined.add(ack.robot)
                self._award_next(rnd, f"{ack.robot} declined round {rnd.round}: {ack.reason or 'no reason'}")
        elif entry.held and entry.robot == ack.robot:
            pass  # a repeated acknowledgement of what it already holds
        elif ack.accept:
            self.counters.stale_acks += 1
            self._robot_claims(entry, ack.robot, ack.round, TaskState.ASSIGNED, None, f"late accept by {ack.robot}")
        else:
            self.counters.stale_acks += 1
        self._pump()

    def progress(self, p: TaskProgress) -> None:
        """A robot's report on a task of ours: progress, completion, failure or a transfer under way."""
        self.hearing.heard(p.robot, p.t)
        self._report(p.task_id, p.robot, p.round, p.state, p.body, p.reason)

    def status_seen(self, status: TaskStatus, role: str, speaker: str) -> None:
        """A TaskStatus somebody else published: who holds what, and robots' reports on our tasks."""
        if status.station == self.station and role == "station":
            return
        if role == "station" and speaker == status.station:
            self._heard_owner(status)
        if status.robot and status.task_id not in self.tasks:
            self._heard_holding(status.robot, status.task_id, status.state in HELD)
        if role == "robot" and status.robot:
            self.hearing.heard(status.robot, status.t)
        if role == "robot" and status.task_id in self.tasks and status.robot:
            self._report(status.task_id, status.robot, status.round, status.state, None, status.reason)
        self._pump()

    def robot_info(self, info: RobotInfo) -> None:
        """What a robot says of itself: the task it is committed to and the one queued after it, if any."""
        self.hearing.heard(info.robot, info.t)
        self._heard_robot(info)
        self._pump()

    def transfer_announced(self, ann: AuctionAnnouncement, robot: str) -> None:
        """The holding robot auctions the rest of our task (a transfer round)."""
        entry = self.tasks.get(ann.task.id)
        if entry is None or not entry.held or entry.robot != robot or ann.round < entry.round:
            return
        if entry.state != TaskState.TRANSFERRING or ann.round > entry.round:
            entry.round = ann.round
            self._change(entry, TaskState.TRANSFERRING, f"{robot} auctions the rest in round {ann.round}")

    # Rounds ------------------------------------------------------------------------------------------
    def _pump(self) -> None:
        if self.now is None or self._batching:
            return
        if self.grace_until is not None and self.now >= self.grace_until:
            gone, self.unconfirmed, self.grace_until = sorted(self.unconfirmed - self.alive), set(), None
            for robot in gone:
                self.robot_lost(robot, "gone while the station was down")
        for robot, why in self.hearing.silent(list(self._held_by), self.now):
            for entry in self.held_by(robot):
                self._requeue_remaining(entry, why)
        if self.hearing.back:  # a robot back from silence (a healed partition) hears the queue at once
            self.hearing.back.clear()
            for entry in map(self.tasks.get, self._queued):
                entry.not_before = min(entry.not_before, self.now)
        closing = []
        for rnd in list(self.rounds.values()):
            if rnd.collecting:
                if self.now >= rnd.deadline + self.lag or self._everyone_answered(rnd):
                    closing.append(rnd)
                elif self._waiting(rnd) and self._resend_due(rnd.last_announce, self.config.announce_retry_s):
                    rnd.last_announce = self.now
                    self._out.append(Announce(rnd.announcement))
            elif rnd.candidate is not None and self._resend_due(rnd.last_sent, self.config.award_retry_s):
                if rnd.attempts >= self.config.award_attempts:
                    self.counters.no_ack += 1
                    rnd.declined.add(rnd.candidate)
                    self._award_next(rnd, f"no acknowledgement from {rnd.candidate} after {rnd.attempts} awards")
                else:
                    self._send_award(rnd)
        if closing:
            self._close_all(closing)
        self._announce_due()

    def _resend_due(self, since: float, period: float) -> bool:
        """A re-send is due ``period`` after ``since``, never before an answer could be back: in lockstep a robot
        acts on our message one lag after its stamp and we on its answer one lag later, so a re-send within
        two lags (0.8 s with 0.2 s steps) only makes every robot answer twice."""
        return self.now - since >= max(period, 2 * self.lag + 1e-6)

    def _room(self, robot: str) -> bool:
        return not self.is_busy(robot) and robot not in self.distressed

    def _announce_due(self) -> None:
        if not self._queued or len(self.rounds) >= self.config.max_parallel:
            return
        if all(self.is_busy(r) for r in self.alive):
            # every robot is full (or none is alive): the next one with room hears at once. A robot calling
            # for help counts as having room: its bid is how it says it works again.
            return
        # No more rounds at once than our share of the robots with room (the stations with tasks waiting
        # share them): each round needs one, and rounds beyond would end with their bidders gone to other
        # rounds, announced again to every robot.
        room = sum(not self.is_busy(r) for r in self.alive)  # as above: one calling for help counts
        limit = min(self.config.max_parallel, max(1, -(-room // self.stations_waiting())))
        if len(self.rounds) >= limit:
            return
        in_flight = any(r.candidate is not None for r in self.rounds.values())
        if not in_flight:
            self._rematch.clear()
        due = sorted(
            (e for e in map(self.tasks.get, self._queued) if e.not_before <= self.now and e.id not in self._rematch),
            key=lambda e: (-e.priority, e.seq),
        )
        for entry in due:
            if len(self.rounds) >= limit:
                return
            self._open(entry)

    def _open(self, entry: TaskEntry) -> None:
        entry.round += 1
        entry.robot, entry.awarding = None, False
        deadline = self.now + self.config.bid_window_s
        ann = AuctionAnnouncement(
            auction_id=round_id(entry.id, entry.round),
            round=entry.round,
            auctioneer=self.station,
            task=entry.task.header,
            deadline=deadline,
            t=self.now,
            legs=self.legs(entry.task.header) if self.legs is not None else None,
        )
        expected = frozenset(r for r in self.alive if self._room(r))
        self.rounds[entry.id] = Round(entry.id, entry.round, deadline, ann, expected, last_announce=self.now)
        self.counters.rounds += 1
        self._change(entry, TaskState.AUCTIONING, f"round {entry.round} announced, bids due at {deadline:g}")
        self._out.append(Announce(ann))

    def _waiting(self, rnd: Round) -> set[str]:
        """Expected robots that are still alive, free and silent."""
        return {
            r
            for r in rnd.expected
            if r in self.alive and r not in rnd.bids and not self.is_busy(r) and r not in self.distressed
        }

    def _everyone_answered(self, rnd: Round) -> bool:
        return bool(rnd.bids) and not self._waiting(rnd)

    def _close_all(self, closing: list[Round]) -> None:
        """Close the rounds due now; award them jointly (``joint``) or each on its own, in order."""
        closing.sort(key=lambda r: (-self.tasks[r.task_id].priority, self.tasks[r.task_id].seq))
        if not self.config.joint or len(closing) == 1:
            for rnd in closing:
                self._close(rnd)
            return
        for rnd in closing:
            rnd.ranking = rnd.valid_bids(self.plan_changed)
        won = joint.winners(closing, self._eligible_now)
        if rest := [r for r in closing if r.task_id not in won]:  # then robots another station is awarding
            taken = set(won.values())
            won |= joint.winners(rest, lambda rnd, r: r not in taken and self._eligible(rnd, r))
        for rnd in closing:
            robot = won.get(rnd.task_id)
            if robot is not None:
                rnd.ranking = [x for x in rnd.ranking if x[1] == robot] + [x for x in rnd.ranking if x[1] != robot]
                self._award_next(rnd, f"joint close of {len(closing)} rounds", keep=True)
            elif rnd.ranking or rnd.had_finite_bids():
                self._rematch_later(rnd, "its bidders went to other rounds" if rnd.ranking else "stale bids only")
            else:
                self._no_bid(self.tasks[rnd.task_id], rnd)

    def _close(self, rnd: Round) -> None:
        rnd.ranking = rnd.valid_bids(self.plan_changed)
        if not rnd.ranking:
            if rnd.had_finite_bids():  # but none valid: stale bids only
                self._rematch_later(rnd, "stale bids only")
            else:
                self._no_bid(self.tasks[rnd.task_id], rnd)
            return
        self._award_next(rnd, "")

    def _rematch_later(self, rnd: Round, why: str) -> None:
        """Announce the task again without back-off, once the awards in flight are answered."""
        entry = self.tasks[rnd.task_id]
        del self.rounds[rnd.task_id]
        entry.robot, entry.awarding, entry.not_before = None, False, self.t
        self._rematch.add(entry.id)
        self._change(entry, TaskState.QUEUED, f"round {rnd.round}: {why}; announced again when the awards are answered")

    def _eligible(self, rnd: Round, robot: str) -> bool:
        if robot in rnd.declined or robot not in self.alive or robot in self.distressed or self.is_busy(robot):
            return False
        if rnd.bids and robot in rnd.bids and rnd.bids[robot].t <= self.plan_changed.get(robot, -math.inf):
            return False  # its plan changed since it bid (it accepted another task): the bid is stale
        return not any(o is not rnd and o.candidate == robot for o in self.rounds.values())

    def _eligible_now(self, rnd: Round, robot: str) -> bool:
        return self._eligible(rnd, robot) and not self.offered_elsewhere(robot)

    def _award_next(self, rnd: Round, why: str, keep: bool = False) -> None:
        """Award the round's best eligible bidder; one another station is awarding now only after the others
        (it would most likely decline), unless ``keep`` (the joint close's pick comes first)."""
        entry = self.tasks[rnd.task_id]
        rnd.candidate = None
        order = rnd.ranking or []
        for value, robot in order if keep else sorted(order, key=lambda x: self.offered_elsewhere(x[1])):
            if self._eligible(rnd, robot):
                rnd.candidate, rnd.value, rnd.attempts, rnd.last_sent = robot, value, 0, -math.inf
                entry.robot, entry.awarding = robot, True
                reason = f"awarding round {rnd.round} to {robot} (BID {value:.4g})"
                self._change(entry, TaskState.AUCTIONING, f"{why}; {reason}" if why else reason)
                self._send_award(rnd)
                return
        reason = f"{why}; no bidder of round {rnd.round} left" if why else "no eligible bidder"
        if entry.no_bid_rounds == 0 and rnd.ranking:
            # its bidders took other tasks since: they bid again from their new plans, without back-off
            # (once: a second such round in a row backs off as usual)
            entry.no_bid_rounds = 1
            self._rematch_later(rnd, reason)
            return
        del self.rounds[rnd.task_id]
        self._requeue(entry, reason, 1)

    def _send_award(self, rnd: Round) -> None:
        rnd.attempts += 1
        rnd.last_sent = self.t
        self.counters.awards_sent += 1
        entry = self.tasks[rnd.task_id]
        self._out.append(
            SendAward(
                Award(
                    auction_id=rnd.id,
                    round=rnd.round,
                    task_id=entry.id,
                    robot=rnd.candidate,
                    auctioneer=self.station,
                    value=rnd.value,
                    attempt=rnd.attempts,
                    t=self.t,
                    task=entry.task,
                )
            )
        )

    def _assigned(self, entry: TaskEntry, rnd: Round, robot: str) -> None:
        self.hearing.heard(robot, self.t)  # a new holder gets the whole lease from the hand-over
        del self.rounds[entry.id]
        entry.robot, entry.awarding, entry.no_bid_rounds = robot, False, 0
        how = f"(BID {rnd.value:.4g})" if rnd.ranking else "(award resumed after a restart)"
        self._change(entry, TaskState.ASSIGNED, f"{robot} accepted round {rnd.round} {how}")

    def _no_bid(self, entry: TaskEntry, rnd: Round) -> None:
        del self.rounds[entry.id]
        self.answers[entry.id] = rnd.answers()
        answers = f"{len(rnd.bids)} answer(s), none finite ({self.answers[entry.id]})" if rnd.bids else "no answer"
        self._requeue(entry, f"round {rnd.round}: {answers}", 1)

    def _requeue(self, entry: TaskEntry, why: str, no_bid: int) -> None:
        entry.no_bid_rounds += no_bid
        entry.robot, entry.awarding = None, False
        if self.config.max_rounds and entry.round >= self.config.max_rounds:
            self._change(entry, TaskState.FAILED, f"{why}; gave up after {entry.round} rounds")
            return
        delay = self.config.backoff(entry.no_bid_rounds)
        entry.not_before = self.t + delay
        self._change(entry, TaskState.QUEUED, f"{why}; next round at {entry.not_before:g} (back-off {delay:g} s)")

    def _requeue_remaining(self, entry: TaskEntry, why: str) -> None:
        """Queue the sub-tasks not yet done, starting where the last done one left off."""
        self.rounds.pop(entry.id, None)
        body = entry.task.body
        if body and all(s.done for s in body):
            self._change(entry, TaskState.COMPLETED, f"{why}; every sub-task was already reported done")
            return
        header = msgspec.structs.replace(entry.task.header, start=entry.remaining_start())
        entry.task = msgspec.structs.replace(entry.task, header=header)
        entry.robot, entry.awarding, entry.no_bid_rounds, entry.not_before = None, False, 0, self.t
        self._change(entry, TaskState.QUEUED, f"{why}; re-auctioning {sum(not s.done for s in body)} sub-task(s)")

    # Restart -----------------------------------------------------------------------------------------
    def recover(self, alive: set[str]) -> None:
        """Carry on from the database after a restart, given the robots alive now.

        An award in flight is re-sent to the same robot (it answers a repeated award as before); a round
        that was collecting starts again as a new round (its bids were lost); a task held by a robot that
        does not show up alive within ``recover_grace_s`` of the first clock tick is re-auctioned from its
        last reported progress (a liveliness query right after start can miss tokens).
        """
        self.alive = set(alive)
        for entry in self.tasks.values():
            self.now = max(self.now or 0.0, entry.updated)
        for entry in self.tasks.values():
            if entry.state == TaskState.AUCTIONING and entry.awarding and entry.robot:
                rnd = Round(entry.id, entry.round, entry.updated, ranking=[], candidate=entry.robot)
                self.rounds[entry.id] = rnd
            elif entry.state == TaskState.AUCTIONING:
                entry.not_before = 0.0
                self._change(entry, TaskState.QUEUED, f"station restarted during round {entry.round}")
            elif entry.held and entry.robot not in self.alive:
                self.unconfirmed.add(entry.robot)
        # Decisions wait for the world's clock.
        self.now = None
