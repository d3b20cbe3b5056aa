"""The world's clock: free-running at a speed factor, or lockstep with every participant.

Free-running: step ``k`` is due at wall time ``start + k * dt / speed``. If the world falls more than
``max_lag`` wall seconds behind (a slow machine, a debugger) it drops the backlog instead of racing.

Lockstep: the world publishes ``Clock(step=k)`` after step ``k``'s RobotStates, then waits. Each
participant reads what is stamped with step ``k`` or earlier, publishes its outputs (commands stamped
``k``), then ``StepDone(step=k)``. The world advances to ``k + 1`` once every participant has reported
``StepDone`` with ``step >= k`` and at least ``max(expect, 1)`` participants have joined once: a world
with nobody to wait for holds its clock, and ``expect`` makes every run start with the same set (a
participant that leaves later, such as a robot killed mid-run, does not stop the clock).
Commands that arrived before the advance act in the step ``k -> k + 1``.

Who is a participant (the world must know whom to wait for):

- a robot, from its accepted registration on;
- a station, from the moment its liveliness token (``<fleet>/station/<id>/alive``) appears;
- any robot or station that sends a ``StepDone`` while not a participant (it rejoins).

A participant leaves when its liveliness token vanishes (a process that dies or closes its session), or
when it has been silent for ``timeout`` wall seconds while the world waited for it (logged as evicted).
A participant that joins while step ``k`` is pending is waited for from step ``k`` on; the world
republishes ``Clock(k)`` at once so the newcomer need not wait for it.
"""

from __future__ import annotations

from dataclasses import dataclass


class FreeClock:
    """Wall-time schedule of a free-running world."""

    def __init__(self, dt: float, speed: float, now: float, max_lag: float = 1.0) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.period = dt / speed
        self.start, self.base_step, self.max_lag = now, 0, max_lag
        self.dropped_steps = 0

    def wait(self, step: int, now: float) -> float:
        """Wall seconds until step ``step`` is due (<= 0: due now)."""
        due = self.start + (step - self.base_step) * self.period
        if now - due > self.max_lag:
            self.dropped_steps += int((now - due) / self.period)
            self.start, self.base_step = now, step
            return 0.0
        return due - now

    def rebase(self, step: int, now: float) -> None:
        """Step ``step`` is due now (the world jumped its clock to resume a restarted fleet)."""
        self.start, self.base_step = now, step


@dataclass
class Participant:
    role: str
    id: str
    #: First step this participant is waited for.
    since: int
    #: Highest step it reported done (-1: none yet).
    done: int = -1
    #: Wall time it was last heard of, or joined.
    heard: float = 0.0


class Lockstep:
    """Who the world waits for, and whether step ``k`` may end."""

    def __init__(self, expect: int = 0, timeout: float = 10.0) -> None:
        self.expect, self.timeout = expect, timeout
        #: Set once ``expect`` participants were there: a participant that dies later must not hold the clock.
        self.quorum = False
        self.members: dict[tuple[str, str], Participant] = {}
        self.evicted: list[tuple[str, str]] = []

    def join(self, role: str, id_: str, step: int, now: float) -> bool:
        """Add a participant (waited for from ``step`` on); False if it already was one."""
        key = (role, id_)
        if key in self.members:
            self.members[key].heard = now
            return False
        self.members[key] = Participant(role, id_, step, heard=now)
        return True

    def robots(self) -> list[str]:
        """The robots waited for, in id order (``Clock.robots``)."""
        return sorted(id_ for role, id_ in self.members if role == "robot")

    def leave(self, role: str, id_: str) -> bool:
        return self.members.pop((role, id_), None) is not None

    def done(self, role: str, id_: str, step: int, now: float) -> bool:
        """Record a StepDone; returns True when it made the sender a (new) participant."""
        joined = self.join(role, id_, step, now)
        member = self.members[(role, id_)]
        member.done = max(member.done, step)
        member.heard = now
        return joined

    def waiting_for(self, step: int) -> list[Participant]:
        return [m for m in self.members.values() if m.since <= step and m.done < step]

    def ready(self, step: int) -> bool:
        self.quorum = self.quorum or len(self.members) >= max(self.expect, 1)
        return self.quorum and bool(self.members) and not self.waiting_for(step)

    def evict_silent(self, step: int, now: float) -> list[Participant]:
        """Drop participants the world has waited on for more than ``timeout`` wall seconds."""
        gone = [m for m in self.waiting_for(step) if now - m.heard > self.timeout]
        for m in gone:
            self.members.pop((m.role, m.id), None)
            self.evicted.append((m.role, m.id))
        return gone
