"""Help calls (dissertation 3.2.1): recorded with position and reason; the first of a run triggers reassignment.

A robot repeats its help call while it needs help; repeats raise the count of
the open record. The record is resolved when the robot is seen working again
(it bids or reports progress).
"""

from __future__ import annotations

from protocol.messages import HelpCall, HelpQuery, HelpRecord

from .records import HelpEntry


class HelpDesk:
    """The help calls one station heard; ``dirty`` lists the entries to persist."""

    def __init__(self, entries: list[HelpEntry] = ()) -> None:
        self.entries: list[HelpEntry] = list(entries)
        self.dirty: list[HelpEntry] = []

    def open_call(self, robot: str) -> HelpEntry | None:
        return next((h for h in reversed(self.entries) if h.robot == robot and not h.resolved), None)

    def call(self, c: HelpCall, t: float) -> bool:
        """Record a call; True when it opens a new record (then the caller's task is reassigned)."""
        entry = self.open_call(c.robot)
        if entry is not None and entry.reason == c.reason.value:
            entry.count += 1
            entry.last_t, entry.x, entry.y = t, c.pose.x, c.pose.y
            entry.text = c.text or entry.text
            entry.task_id = c.task_id or entry.task_id
            self.dirty.append(entry)
            return False
        if entry is not None:  # a new reason closes the old record
            entry.resolved = True
            self.dirty.append(entry)
        entry = HelpEntry(c.robot, c.reason.value, c.text, c.pose.x, c.pose.y, c.task_id, t, t)
        self.entries.append(entry)
        self.dirty.append(entry)
        return True

    def working_again(self, robot: str) -> None:
        entry = self.open_call(robot)
        if entry is not None:
            entry.resolved = True
            self.dirty.append(entry)

    def query(self, q: HelpQuery) -> list[HelpRecord]:
        return [
            HelpRecord(
                robot=h.robot,
                reason=h.reason,
                text=h.text,
                x=h.x,
                y=h.y,
                task_id=h.task_id,
                t=h.last_t,
                count=h.count,
                resolved=h.resolved,
            )
            for h in self.entries
            if q.robot is None or h.robot == q.robot
        ]

    def take_dirty(self) -> list[HelpEntry]:
        out = list({id(h): h for h in self.dirty}.values())
        self.dirty.clear()
        return out
