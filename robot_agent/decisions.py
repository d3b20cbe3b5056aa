"""What a skill decides about the robot, returned for the agent to apply (``Commitment.apply``).

The flow has one direction: a leaf (or an inbox handler) asks a skill, the skill answers with an
``Outcome`` (the leaf's status and its decisions, in order), and the agent applies them. A skill never
commits, releases or changes another skill itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.messages import HelpReason

from .context import Assignment


@dataclass(frozen=True)
class Commit:
    """Take ``assignment`` on now (an award accepted while free)."""

    assignment: Assignment


@dataclass(frozen=True)
class Enqueue:
    """Take ``assignment`` on after the current task (an award accepted while committed)."""

    assignment: Assignment


@dataclass(frozen=True)
class Release:
    """Free of the current task; start the queued one if ``keep_queue``, else give it back."""

    why: str
    keep_queue: bool = False


@dataclass(frozen=True)
class DropQueued:
    """The owner says someone else holds the queued task: forget it (nothing to give back)."""


@dataclass(frozen=True)
class NeedHelp:
    """Why the robot needs help in this tick (CallHelp sends it)."""

    reason: HelpReason
    text: str


@dataclass(frozen=True)
class Carry:
    """The robot now carries ``item`` (None: nothing)."""

    item: str | None


@dataclass(frozen=True)
class HandingOff:
    """A transfer round of the current task opened: the leg under way ends ``transferred`` and the owner
    hears the task is transferring, because ``reason``."""

    reason: str


@dataclass(frozen=True)
class HandedOver:
    """The current task changed hands in this step (CommitmentChanged)."""


@dataclass(frozen=True)
class Recharged:
    """Docked: the tasks given up may be bid for again."""


Decision = Commit | Enqueue | Release | DropQueued | NeedHelp | Carry | HandingOff | HandedOver | Recharged


@dataclass(frozen=True)
class Outcome:
    """A leaf's status (``robot_agent.bt``: SUCCESS, FAILURE, RUNNING) and what it decided, in order."""

    status: int
    decisions: tuple[Decision, ...] = ()
