"""Executing the committed task (ExecuteTask, NotifyFinish): its sub-tasks in order, with progress reports.

The sub-tasks are ``go_to`` (drive there), ``pick`` / ``drop`` (stand still for their duration; a pick
means carrying a payload), ``wait`` and ``handover`` (drive next to the robot that handed the task over,
then take its payload). Each one done is marked done and reported to the owner station as a
``TaskProgress`` (and as a robot ``TaskStatus`` for other robots). The CID legs are measured here: the
virtual task to the task start, then the real task to its end; NotifyFinish stores the real row and
reports completion, re-sent until the owner confirms it.

The robot drops its task when the owner's ``TaskStatus`` names someone else (or queues it again) at its
round or later: the station's record is the authority (design note 4). Freeing the robot (``Release``),
dropping the queued task and what it carries are decisions returned for the agent to apply.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import msgspec

from protocol import keys
from protocol.messages import (
    Drop,
    GoTo,
    Handover,
    Pick,
    Task,
    TaskProgress,
    TaskState,
    TaskStatus,
    TaskTransfer,
    TransferAck,
    Wait,
)

from .bt import FAILURE, RUNNING, SUCCESS
from .context import Assignment, Outbox, RobotContext
from .decisions import Carry, Decision, DropQueued, Outcome, Release
from .driver import Steering
from .lease import OwnerLease
from .robot_cid import Leg, RobotCID

log = logging.getLogger("btfleet.robot.executor")

#: States in which the owner's record says a robot holds the task.
HELD_STATES = (TaskState.ASSIGNED, TaskState.UNDERWAY, TaskState.TRANSFERRING)
#: How close a taker comes to the robot handing over a payload (it stands on the meeting point).
HANDOVER_DISTANCE_M = 1.0
HANDOVER_S = 2.0


#: Completion reports: the longest wait between re-sends (simulated seconds), and how many are sent in all
#: (1 + 2 + 4 + 8 + 226 x 16 s: about an hour simulated).
CONFIRM_MAX_S = 16.0
CONFIRM_TRIES = 230


@dataclass
class _Final:
    """A completion report the owner has not confirmed yet."""

    owner: str
    progress: TaskProgress
    status: TaskStatus
    sent_at: float
    tries: int = 1


class Executor:
    """Runs the sub-tasks of the context's ``assignment``; one instance per robot."""

    def __init__(self, ctx: RobotContext, cid: RobotCID, steering: Steering, out: Outbox, *,
                 transfer_wait_s: float = 10.0, confirm_s: float = 1.0) -> None:  # fmt: skip
        self.ctx = ctx
        self.cid = cid
        self.steering = steering
        self.out = out
        self.transfer_wait_s = transfer_wait_s
        self.confirm_s = confirm_s
        self._sub: int | None = None
        self._sub_started = 0.0
        self.approach: Leg | None = None
        self.real: Leg | None = None
        self.finals: dict[str, _Final] = {}
        self.completed: list[str] = []
        #: (task id, round) of tasks the robot told their owner it does not hold.
        self.disowned: set[tuple[str, int]] = set()
        self._handover_at: tuple[int, float] | None = None
        #: No sub-task step once the owner has been silent for the lease (robot_agent/lease.py).
        self.lease = OwnerLease()

    # Commitment -------------------------------------------------------------------------------------
    def begin(self, a: Assignment) -> None:
        """A new commitment: measure the virtual task to the task start from here."""
        self._sub = None
        self.approach, self.real = None, None
        if a.task is not None:
            self._start_legs(a)

    def _start_legs(self, a: Assignment) -> None:
        ag, cid = self.ctx, self.cid
        h = a.task.header
        here = ag.position()
        start, goal = (h.start.x, h.start.y), (h.goal.x, h.goal.y)
        done_any = any(s.done for s in a.task.body)
        if done_any or math.dist(here, start) < 0.5:
            self.real = cid.begin("real", here, goal, ag.now, ag.battery(), ag.odometer(), h.requirements,
                                  via=self._via(a.task))  # fmt: skip
        else:
            self.approach = cid.begin("virtual", here, start, ag.now, ag.battery(), ag.odometer())

    @staticmethod
    def _via(task: Task) -> list[tuple[float, float]]:
        return [(s.x, s.y) for s in task.body if isinstance(s, GoTo | Handover) and not s.done][:-1]

    # ExecuteTask ----------------------------------------------------------------------------------------
    def tick(self) -> Outcome:
        ag = self.ctx
        a: Assignment | None = ag.assignment
        if a is None:
            return Outcome(FAILURE)
        if a.task is None:  # a transfer award: the body follows in TaskTransfer
            if ag.now - a.waiting_since > self.transfer_wait_s:
                return Outcome(
                    FAILURE, self.abort(f"no TaskTransfer from {a.auctioneer} within {self.transfer_wait_s:g} s")
                )
            return Outcome(RUNNING)
        if not self.lease.allows(a.task_id, a.round, a.owner, ag.now):
            return Outcome(RUNNING, self._on_hold(a))
        body = a.task.body
        i = next((k for k, s in enumerate(body) if not s.done), None)
        if i is None:
            return Outcome(SUCCESS)
        if i != self._sub:
            self._sub, self._sub_started = i, ag.now
        sub = body[i]
        if isinstance(sub, GoTo | Handover):
            tol = HANDOVER_DISTANCE_M if isinstance(sub, Handover) else sub.tolerance_m
            step = self.steering.toward((sub.x, sub.y), tol)
            if step.failed:
                return Outcome(FAILURE, self.abort(step.reason))
            if not step.arrived:
                return Outcome(RUNNING)
            self.steering.stop()
            if isinstance(sub, Handover) and ag.now - self._arrived_at(i) < HANDOVER_S:
                return Outcome(RUNNING)
        elif isinstance(sub, Pick | Drop | Wait) and ag.now - self._sub_started < sub.duration_s:
            return Outcome(RUNNING)
        return Outcome(RUNNING, self._done(a, i))

    def _on_hold(self, a: Assignment) -> tuple[Decision, ...]:
        """The owner has been silent for longer than the lease: stand still and report to it until it answers
        (``on_status``); a timed sub-task starts its time again afterwards."""
        self.steering.stop()
        self._sub = None
        if self.lease.report_due(self.ctx.now):
            self.report(TaskState.UNDERWAY if any(s.done for s in a.task.body) else TaskState.ASSIGNED)
        return ()

    def _arrived_at(self, i: int) -> float:
        """When the robot arrived at the handover point (the timer starts on the first arrived step)."""
        if self._handover_at is None or self._handover_at[0] != i:
            self._handover_at = (i, self.ctx.now)
        return self._handover_at[1]

    def _done(self, a: Assignment, i: int) -> tuple[Decision, ...]:
        """Sub-task ``i`` is done: mark it, measure the real task from here on, report progress."""
        ag, cid = self.ctx, self.cid
        sub = a.task.body[i]
        body = list(a.task.body)
        body[i] = msgspec.structs.replace(sub, done=True)
        a.task = msgspec.structs.replace(a.task, body=body)
        carry: tuple[Decision, ...] = ()
        if isinstance(sub, Pick | Handover):
            carry = (Carry(sub.item),)
        elif isinstance(sub, Drop):
            carry = (Carry(None),)
        log.info("%s: sub-task %d (%s) done", a.task_id, i, type(sub).__name__)
        if self.approach is not None and isinstance(sub, GoTo):
            cid.store_row(self.approach.row(ag.now, ag.battery(), ag.odometer(), "finished", ag.position()))
            self.approach = None
            h = a.task.header
            self.real = cid.begin("real", ag.position(), (h.goal.x, h.goal.y), ag.now, ag.battery(), ag.odometer(),
                                  h.requirements, via=self._via(a.task))  # fmt: skip
        self.report(TaskState.UNDERWAY)
        return carry

    def report(self, state: TaskState, reason: str = "") -> TaskProgress:
        """Tell the owner station (progress) and every listener (robot TaskStatus) how the task stands."""
        ag = self.ctx
        a: Assignment = ag.assignment
        body = list(a.task.body) if a.task else []
        done = sum(s.done for s in body)
        pred = a.bid.legs[1] if a.bid is not None and len(a.bid.legs) > 1 else None
        actual_t = (ag.now - self.real.t0) / 60 if self.real else 0.0
        actual_b = (self.real.battery0 - ag.battery()) if self.real else 0.0
        progress = TaskProgress(
            task_id=a.task_id,
            robot=ag.id,
            round=a.round,
            state=state,
            body=body,
            dT_pred_min=_finite(pred.dT) if pred else 0.0,
            dB_pred_pct=_finite(pred.dB) if pred else 0.0,
            dT_actual_min=max(actual_t, 0.0),
            dB_actual_pct=max(min(actual_b, 1000.0), -100.0),
            distance_m=max(ag.odometer() - (self.real.odometer0 if self.real else ag.odometer()), 0.0),
            t=ag.now,
            reason=reason,
        )
        status = TaskStatus(
            task_id=a.task_id,
            state=state,
            station=a.owner,
            robot=ag.id,
            progress=done / len(body) if body else 0.0,
            done_subtasks=done,
            round=a.round,
            t=ag.now,
            reason=reason,
        )
        self.out.publish(keys.PROGRESS, progress, subject=a.owner)
        self.out.publish(keys.TASK_STATUS, status)
        if state == TaskState.COMPLETED:
            self.finals[a.task_id] = _Final(a.owner, progress, status, ag.now)
        return progress

    def halt(self) -> None:
        """ExecuteTask halted (a transfer, help): stop; the progress made so far stays."""
        self.steering.stop()

    # NotifyFinish ----------------------------------------------------------------------------------------
    def finish(self) -> Outcome:
        ag = self.ctx
        a: Assignment | None = ag.assignment
        if a is None:
            return Outcome(FAILURE)
        self.report(TaskState.COMPLETED)
        if self.real is not None:
            row = self.real.row(ag.now, ag.battery(), ag.odometer(), "finished", ag.position())
            self.cid.store_row(row)
            if row.V > 0:
                self.cid.avg_speed = row.V
        self.completed.append(a.task_id)
        log.info("%s completed", a.task_id)
        return Outcome(SUCCESS, (Release("completed", keep_queue=True),))

    def abort(self, reason: str) -> tuple[Decision, ...]:
        """Give the task back to its owner (failed here; the station queues the rest again)."""
        a = self.ctx.assignment
        if a is None:
            return ()
        log.warning("%s aborted: %s", a.task_id, reason)
        if a.task is not None:
            self.report(TaskState.FAILED, reason)
        self.store_partial("aborted")
        return (Release(f"aborted: {reason}"),)

    def store_partial(self, outcome: str) -> None:
        """Store the leg under way with ``outcome`` (aborted, transferred): the seed's rows on abort."""
        ag = self.ctx
        for leg in (self.approach, self.real):
            if leg is not None and ag.now - leg.t0 > 0:
                self.cid.store_row(leg.row(ag.now, ag.battery(), ag.odometer(), outcome, ag.position()))
        self.approach, self.real = None, None

    # Messages ----------------------------------------------------------------------------------------
    def on_status(self, status: TaskStatus, role: str, speaker: str) -> tuple[Decision, ...]:
        """The owner's word on our task: confirm a completion, drop a task it gave to someone else, or disown
        one it says we hold."""
        final = self.finals.get(status.task_id)
        if final and role == "station" and speaker == final.owner and status.state == TaskState.COMPLETED:
            del self.finals[status.task_id]
        if role == "station":
            self.lease.answered(status, speaker, self.ctx.id, self.ctx.now)
            self._disown(status, speaker)
        me = self.ctx.id
        out: tuple[Decision, ...] = ()
        q: Assignment | None = self.ctx.queued
        mine = q is not None and role == "station" and speaker == q.owner and status.task_id == q.task_id
        if mine and status.round >= q.round and (status.robot != me or status.state not in HELD_STATES):
            log.warning("%s (queued): owner %s says %s (%s); dropping it", q.task_id, speaker, status.state,
                        status.robot)  # fmt: skip
            out = (DropQueued(),)
        a: Assignment | None = self.ctx.assignment
        if a is None or role != "station" or speaker != a.owner or status.task_id != a.task_id:
            return out
        if status.state == TaskState.TRANSFERRING or status.round < a.round:
            return out
        if status.robot != me or status.state in (TaskState.QUEUED, TaskState.FAILED):
            log.warning("%s: owner %s says %s (%s); dropping it", a.task_id, speaker, status.state, status.robot)
            self.store_partial("aborted")
            return (*out, Release(f"owner gave it to {status.robot or 'nobody'}", keep_queue=True))
        return out

    def _disown(self, status: TaskStatus, owner: str) -> None:
        """The owner names this robot as the holder of a task it neither holds nor finished (the robot dropped
        it while the owner took a late acknowledgement as acceptance): a FAILED report says so, once per
        round, and the owner auctions the task again instead of waiting for a robot that will never do it."""
        ag = self.ctx
        if status.robot != ag.id or status.state not in (TaskState.ASSIGNED, TaskState.UNDERWAY):
            return
        held = {x.task_id for x in (ag.assignment, ag.queued) if x is not None}
        key = (status.task_id, status.round)
        if status.task_id in held or status.task_id in self.finals or status.task_id in self.completed:
            return
        if key in self.disowned:
            return
        if len(self.disowned) > 1000:
            self.disowned.clear()
        self.disowned.add(key)
        why = f"{ag.id} does not hold it (dropped before round {status.round} was confirmed)"
        log.warning("%s: owner %s says we hold it in round %d; we do not: reporting it failed", status.task_id,
                    owner, status.round)  # fmt: skip
        report = TaskProgress(task_id=status.task_id, robot=ag.id, round=status.round, state=TaskState.FAILED,
                              t=ag.now, reason=why)  # fmt: skip
        self.out.publish(keys.PROGRESS, report, subject=owner)

    def give_back(self, q: Assignment, reason: str) -> None:
        """Report a queued task (never started) failed to its owner, which auctions it again."""
        ag = self.ctx
        body = list(q.task.body) if q.task else []
        progress = TaskProgress(task_id=q.task_id, robot=ag.id, round=q.round, state=TaskState.FAILED, body=body,
                                t=ag.now, reason=reason)  # fmt: skip
        status = TaskStatus(task_id=q.task_id, state=TaskState.FAILED, station=q.owner, robot=ag.id, round=q.round,
                            t=ag.now, reason=reason)  # fmt: skip
        self.out.publish(keys.PROGRESS, progress, subject=q.owner)
        self.out.publish(keys.TASK_STATUS, status)

    def on_transfer(self, msg: TaskTransfer) -> None:
        """The rest of a transferred task, from the robot whose transfer round we won."""
        ag = self.ctx
        a: Assignment | None = ag.assignment
        ok = a is not None and a.auction_id == msg.auction_id and msg.to_robot == ag.id
        if ok and a.task is None:
            a.task = msg.task
            a.owner = msg.task.header.owner_station
            self._start_legs(a)
            log.info("%s: took over from %s (%d sub-tasks left)", a.task_id, msg.from_robot,
                     sum(not s.done for s in msg.task.body))  # fmt: skip
        reason = "" if ok else "not the winner of this round"
        ack = TransferAck(auction_id=msg.auction_id, round=msg.round, robot=ag.id, ok=ok, reason=reason, t=ag.now)
        self.out.publish(keys.TRANSFER_ACK, ack, subject=msg.from_robot)

    def timers(self) -> None:
        """Re-send completions the owner has not confirmed (messages may be lost), after 1, 2, 4, 8, then
        every 16 simulated seconds, for about an hour: a station that is down for a while (a lockstep
        world runs on without it) still hears the completion when it is back."""
        ag = self.ctx
        for task_id, final in list(self.finals.items()):
            if ag.now - final.sent_at >= min(self.confirm_s * 2 ** (final.tries - 1), CONFIRM_MAX_S):
                if final.tries >= CONFIRM_TRIES:
                    del self.finals[task_id]
                    continue
                final.sent_at, final.tries = ag.now, final.tries + 1
                self.out.publish(keys.PROGRESS, final.progress, subject=final.owner)
                self.out.publish(keys.TASK_STATUS, final.status)


def _finite(x: float) -> float:
    return x if math.isfinite(x) else 0.0
