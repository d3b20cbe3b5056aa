"""What the robot holds, and the one place where the skills' decisions are applied.

The robot holds at most one task (``RobotFacts.assignment``) and one more won while committed
(``queued``, queue depth 1, like Open-RMF's task queues). ``Commitment.apply`` takes a skill's ``Outcome``
and carries out its decisions in order: take a task on, queue one, free the robot (starting the queued
task or giving it back), note what it carries, why it needs help, a task handed over or a recharge.
Every change of what the robot holds is published at once (``RobotInfo``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from protocol.messages import TaskState

from .checks import Checks
from .context import Assignment, RobotFacts
from .decisions import (
    Carry,
    Commit,
    Decision,
    DropQueued,
    Enqueue,
    HandedOver,
    HandingOff,
    NeedHelp,
    Outcome,
    Recharged,
    Release,
)
from .driver import Driver
from .executor import Executor

log = logging.getLogger("btfleet.robot")


class Commitment:
    """Applies decisions to ``facts``; ``changed`` publishes the robot's info when what it holds changed."""

    def __init__(self, facts: RobotFacts, queue_depth: int, executor: Executor, driver: Driver, checks: Checks,
                 changed: Callable[[], None]) -> None:  # fmt: skip
        self.facts = facts
        self.queue_depth = min(max(queue_depth, 0), 1)
        self.executor = executor
        self.driver = driver
        self.checks = checks
        self.changed = changed

    def apply(self, outcome: Outcome) -> int:
        """Carry out ``outcome``'s decisions in order; its status (for the leaf that asked)."""
        for decision in outcome.decisions:
            self.decide(decision)
        return outcome.status

    def apply_all(self, decisions: tuple[Decision, ...]) -> None:
        for decision in decisions:
            self.decide(decision)

    def decide(self, d: Decision) -> None:
        f = self.facts
        if isinstance(d, Commit):
            self.commit(d.assignment)
        elif isinstance(d, Enqueue):
            self.enqueue(d.assignment)
        elif isinstance(d, Release):
            self.release(d.why, d.keep_queue)
        elif isinstance(d, DropQueued):
            f.queued = None
        elif isinstance(d, NeedHelp):
            f.why = (d.reason, d.text)
        elif isinstance(d, Carry):
            f.carrying = d.item
        elif isinstance(d, HandingOff):
            self.executor.store_partial("transferred")
            self.executor.report(TaskState.TRANSFERRING, d.reason)
        elif isinstance(d, HandedOver):
            f.transferred = True
        elif isinstance(d, Recharged):
            f.gave_up.clear()  # recharged: it may try the tasks it gave up again
        else:
            raise TypeError(f"not a decision: {d!r}")

    # Holding -----------------------------------------------------------------------------------------
    def commit(self, assignment: Assignment) -> None:
        self.facts.assignment = assignment
        self.executor.begin(assignment)
        self.checks.forget("continue")
        self.changed()

    def enqueue(self, assignment: Assignment) -> None:
        """A task won while committed: it waits until the current one is finished."""
        self.facts.queued = assignment
        self.changed()

    def release(self, why: str, keep_queue: bool = False) -> None:
        """Free of the current task; start the queued one if ``keep_queue`` (else it is given back)."""
        f = self.facts
        a = f.assignment
        f.assignment = None
        self.driver.stop()
        if a is not None:
            log.info("free again (%s): %s", a.task_id, why)
        if f.queued is not None and keep_queue:
            nxt, f.queued = f.queued, None
            log.info("starting the queued %s", nxt.task_id)
            self.commit(nxt)
            return
        if f.queued is not None:
            self.give_back_queued(f"the task before it ended: {why}")
        self.changed()

    def give_back_queued(self, why: str) -> None:
        """Hand the queued task back to its owner (reported failed: the owner auctions it again)."""
        f = self.facts
        q, f.queued = f.queued, None
        if q is not None:
            log.info("giving the queued %s back: %s", q.task_id, why)
            self.executor.give_back(q, why)
            self.changed()

    # The queue ---------------------------------------------------------------------------------------
    def watch_queue(self, calling: str | None, transferring: bool) -> None:
        """A robot calling for help (``calling``: the reason) or unable to finish its task gives its queued
        task back at once."""
        f = self.facts
        if f.queued is None:
            return
        a = f.assignment
        if calling is not None:
            self.give_back_queued(f"calling for help: {calling}")
        elif a is not None and (f.cannot_continue == a.auction_id or transferring):
            self.give_back_queued(f"cannot finish {a.task_id}")

    def queue_open(self, transferring: bool) -> bool:
        """Committed to a task it can finish, with room in its queue: it may bid for the next one."""
        f = self.facts
        a = f.assignment
        return (a is not None and a.task is not None and self.queue_depth > 0 and f.queued is None
                and not transferring and f.cannot_continue != a.auction_id)  # fmt: skip

    def busy_reason(self) -> str:
        """Why the robot does not negotiate now (its CANNOT bids say it)."""
        f = self.facts
        if f.assignment is not None:
            return f"committed to {f.assignment.task_id}"
        if f.why is not None:
            return f"calling for help: {f.why[0].value}"
        return "not negotiating now"
