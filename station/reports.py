"""What robots report about this station's tasks, and whom the record believes (the auctioneer's rules for
progress, task status and late accepts; ``station.auctioneer`` builds its rounds on top).

A report from the holder moves the record (progress, completion, failure, a transfer it runs). A report
from a robot the record does not name is a claim: a newer round, or the round the holder is transferring
in, is a transfer and wins; the task's own round is adopted only while the task is between holders; an
older round never is (a late accept or "done" from before a partition must not take or complete it), and
the robot gets the authoritative status instead.
"""

from __future__ import annotations

from protocol.messages import SubTask, TaskState

from .hearing import Hearing
from .ledger import Ledger
from .records import HELD, TaskEntry
from .rounds import Counters, Round


class Reports(Ledger):
    """The report rules over the ledger; the auctioneer supplies its rounds and the hooks below."""

    rounds: dict[str, Round]
    alive: set[str]
    hearing: Hearing
    counters: Counters

    def _pump(self) -> None:
        """Decide what the events so far call for (the auctioneer's)."""
        raise NotImplementedError

    def _assigned(self, entry: TaskEntry, rnd: Round, robot: str) -> None:
        """``robot`` took ``entry`` in ``rnd`` (the auctioneer's)."""
        raise NotImplementedError

    def _requeue_remaining(self, entry: TaskEntry, why: str) -> None:
        """Auction the sub-tasks not done again (the auctioneer's)."""
        raise NotImplementedError

    def _report(
        self, task_id: str, robot: str, round_: int, state: TaskState, body: list[SubTask] | None, reason: str
    ) -> None:
        entry = self.tasks.get(task_id)
        if entry is None:
            self.counters.unknown_reports += 1
            return
        if entry.terminal:  # a repeated final report, or a ghost: either way the record answers
            self._stale(entry)
            return
        if entry.held and entry.robot == robot and round_ < entry.round and entry.state != TaskState.TRANSFERRING:
            self.counters.stale_reports += 1  # from before it won the task again: no say in this round
            self._stale(entry)
        elif entry.held and entry.robot == robot:
            entry.round = max(entry.round, round_)  # a transfer round it runs itself
            self._holder_reports(entry, state, body, reason)
        elif state in HELD | {TaskState.COMPLETED}:
            self._robot_claims(entry, robot, round_, state, body, f"{robot} reports holding it in round {round_}")
        self._pump()

    def _holder_reports(self, entry: TaskEntry, state: TaskState, body: list[SubTask] | None, reason: str) -> None:
        moved = self._take_body(entry, body)
        if state == TaskState.COMPLETED:
            entry.progress, entry.done_subtasks = 1.0, len(entry.task.body)
            self._change(entry, TaskState.COMPLETED, f"{entry.robot} finished" + (f": {reason}" if reason else ""))
        elif state == TaskState.FAILED:
            self._requeue_remaining(entry, f"{entry.robot} failed: {reason or 'no reason'}")
        elif state == TaskState.TRANSFERRING and entry.state != TaskState.TRANSFERRING:
            self._change(entry, TaskState.TRANSFERRING, f"{entry.robot} is transferring the rest")
        elif state in (TaskState.UNDERWAY, TaskState.ASSIGNED) and entry.state == TaskState.ASSIGNED and moved:
            self._change(entry, TaskState.UNDERWAY, f"{entry.robot} under way, {entry.done_subtasks} done")
        elif state == TaskState.UNDERWAY and entry.state == TaskState.ASSIGNED:
            self._change(entry, TaskState.UNDERWAY, f"{entry.robot} under way")
        elif moved:
            self._change(entry, entry.state, f"{entry.robot}: {entry.done_subtasks} sub-task(s) done")

    def _robot_claims(
        self, entry: TaskEntry, robot: str, round_: int, state: TaskState, body: list[SubTask] | None, why: str
    ) -> None:
        """A robot says it holds our task although the record names someone else (or nobody).

        A newer round, or the round the holder is transferring in, is a transfer and wins. The task's own
        round is adopted only while the task is between holders and nobody is being awarded. An older round
        never is (its task was auctioned again since: a late accept or "done" from before a partition must
        not take or complete it); the robot gets the authoritative status and drops it.
        """
        if entry.terminal or round_ < entry.round:
            self.counters.stale_reports += not entry.terminal
            self._stale(entry)
            return
        rnd = self.rounds.get(entry.id)
        if rnd is not None and rnd.candidate == robot and rnd.round == round_ and not rnd.collecting:
            # It accepted and got to work, but the acknowledgement was lost: the report is the acceptance.
            self._assigned(entry, rnd, robot)
            self._holder_reports(entry, state, body, "")
            return
        newer = round_ > entry.round or (entry.state == TaskState.TRANSFERRING and round_ == entry.round)
        free = (not entry.held and (rnd is None or rnd.collecting)) or (entry.held and entry.robot not in self.alive)
        if robot not in self.alive or not (newer or free) or (not newer and self.is_busy(robot)):
            self.counters.stale_reports += 1
            self._stale(entry)
            return
        self.rounds.pop(entry.id, None)
        self.hearing.heard(robot, self.t)
        entry.round = max(entry.round, round_)
        entry.robot, entry.awarding = robot, False
        self._take_body(entry, body)
        self.busy_elsewhere.get(robot, {}).pop(entry.id, None)
        if state == TaskState.COMPLETED:
            entry.progress = 1.0
            self._change(entry, TaskState.COMPLETED, f"{why}; finished")
            return
        new_state = state if state in (TaskState.UNDERWAY, TaskState.TRANSFERRING) else TaskState.ASSIGNED
        self._change(entry, new_state, why)
