"""Lockstep ordering: act only on inputs stamped at least two steps before the current one.

Through one router, messages keep their order per link, and a node's inbox is fed
on Zenoh's network thread (``Node.subscribe``), so what was sent in step k is in
the inbox before the world's ``Clock(k + 1)``. The gate does not rely on that
alone. With Zenoh's default of one Python thread per subscriber, messages of
different subscribers could be drained in another order. Under the load of 50
robots on two cores, a few came even after ``Clock(k + 2)``, and the two runs
diverged. So at clock time T a participant releases the inputs stamped at or
before ``T - 2 dt``, sorted by (stamp, key, arrival), and two lockstep runs with
the same seed see the same inputs at the same steps. ``StepGate.late`` counts
the messages that came after their step was released; each one is logged.

The rule for senders: stamp every message with the simulated time of the step
during which it is published (``t``, or ``stamp`` for world states).

Who is in the fleet is an input too. Liveliness tokens arrive whenever the
network brings them, so in lockstep a participant learns of a robot from the
world's clock instead (``Roster``): ``Clock.robots`` lists the robots the world
waits for, and a participant acts on the last clock of the step before the
current one. The world republishes a step's clock when a robot registers during
it, and always publishes all of step k's clocks before ``Clock(k + 1)``, so the
last one of the step before is the same in every run.

A participant's side of the handshake is ``Participant``: it owns the last step it finished, reports
``StepDone`` once that step's outputs are published, confirms a step again when the world re-sends its
clock, and sends a Keep-alive (the last ``StepDone`` again) while a step runs long. Robots, stations and
the runner all speak through it.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import math
import time
from collections.abc import Callable
from typing import Any, Protocol

from . import keys
from .messages import Clock, StepDone

log = logging.getLogger("btfleet.lockstep")

#: Steps between a message's stamp and the step that acts on it.
LAG_STEPS = 2
#: Wall seconds between Keep-alives while a participant's step runs long: the StepDone of the last step
#: it finished, again. The world evicts a participant it has not heard from for its lockstep_timeout
#: (10 s), and 50 robots bidding for 40 tasks in one step on two cores take longer than that.
KEEPALIVE_S = 2.0


class Publisher(Protocol):
    """What a participant needs of its node: publishing on a topic (``protocol.transport.Node``)."""

    def publish(self, topic: keys.Topic, msg: Any) -> None: ...


class Participant:
    """One lockstep participant's ``StepDone`` reports: done, confirmed again, and Keep-alives.

    ``done_step`` is the last step finished (-1 before the first). Only wall time decides when a
    Keep-alive goes out; the world merely notes that it heard from the participant, and no decision
    reads it, so runs stay reproducible. ``wall`` is the wall clock (``time.monotonic``; tests pass
    their own).
    """

    def __init__(self, node: Publisher, participant: str, role: str,
                 wall: Callable[[], float] = time.monotonic) -> None:  # fmt: skip
        self.node = node
        self.participant = participant
        self.role = role
        self.wall = wall
        self.done_step = -1
        #: Whether the last step was done in lockstep: a free-running participant reports nothing.
        self.lockstep = False
        #: wall() of the last StepDone sent (a report, a confirmation or a Keep-alive).
        self.sent_at = -math.inf

    def fresh(self, step: int) -> bool:
        """A step not finished yet (a clock for it is not a repeat)."""
        return step > self.done_step

    def done(self, step: int, lockstep: bool = True) -> None:
        """``step`` is finished and its outputs are published: report it (in lockstep only)."""
        self.done_step, self.lockstep = step, lockstep
        if lockstep:
            self._send(step)

    def confirm(self, step: int) -> None:
        """The world re-sent the clock of a finished step while it waits for someone: say so again."""
        self._send(step)

    def keep_alive(self) -> bool:
        """Between the parts of a long step: at most every ``KEEPALIVE_S`` wall seconds, send the StepDone
        of the last finished step again. Returns whether one was sent."""
        if not self.lockstep or self.done_step < 0 or self.wall() - self.sent_at < KEEPALIVE_S:
            return False
        self._send(self.done_step)
        return True

    def _send(self, step: int) -> None:
        self.node.publish(keys.STEP_DONE, StepDone(participant=self.participant, role=self.role, step=step))
        self.sent_at = self.wall()


def stamp_of(msg: Any) -> float:
    """A message's simulated-time stamp (``t``, else ``stamp``, else 0)."""
    t = getattr(msg, "t", None)
    if t is None:
        t = getattr(msg, "stamp", 0.0)
    return float(t)


class StepGate:
    """Holds stamped envelopes until the clock is ``LAG_STEPS`` steps past their stamp."""

    def __init__(self, lag_steps: int = LAG_STEPS) -> None:
        self.lag_steps = lag_steps
        self._held: list[tuple[float, str, int, Any]] = []
        self._arrival = itertools.count()
        #: The release limit so far, and how many messages came after it had passed their stamp: each
        #: one is acted on a step later than in a run where it came in time (lockstep is then not
        #: reproducible).
        self._released_to = -math.inf
        self.late = 0
        #: (key, stamp) of what was held lately: a repeat (a re-sent bid or announcement) is not late.
        self._seen: dict[tuple[str, float], None] = {}

    def __len__(self) -> int:
        return len(self._held)

    def lag(self, clock: Clock) -> float:
        """How far, in simulated seconds, decisions trail the clock."""
        return self.lag_steps * clock.dt

    def hold(self, envelope: Any) -> None:
        stamp = stamp_of(envelope.msg)
        first = (envelope.key, stamp) not in self._seen
        if first:
            self._seen[(envelope.key, stamp)] = None
            if len(self._seen) > 4096:
                del self._seen[next(iter(self._seen))]
        if first and stamp <= self._released_to:
            self.late += 1
            if self.late == 1 or self.late % 100 == 0:
                log.warning("lockstep: %s stamped %.2f s came after its step was released (%d so far)",
                            envelope.key, stamp, self.late)  # fmt: skip
        heapq.heappush(self._held, (stamp, envelope.key, next(self._arrival), envelope))

    def release(self, clock: Clock) -> list[Any]:
        """Everything stamped at or before ``clock.t - lag``, in (stamp, key, arrival) order."""
        limit = clock.t - self.lag(clock) + 1e-9
        self._released_to = max(self._released_to, limit)
        out = []
        while self._held and self._held[0][0] <= limit:
            out.append(heapq.heappop(self._held)[3])
        return out

    def release_all(self) -> list[Any]:
        """Everything held, in order (free-running mode has no gate)."""
        out = [entry[3] for entry in sorted(self._held)]
        self._held.clear()
        return out


class Roster:
    """The robots that joined the fleet, learnt in an order and at steps that do not depend on timing.

    Free-running, a robot joins when its liveliness token appears. In lockstep it joins at the step
    after the last clock that first listed it. Losses are not the roster's business: a vanished token
    is a fault, acted on at once.
    """

    def __init__(self) -> None:
        self._live: set[str] = set()
        self._reported: set[str] = set()
        self._epoch = -1
        self._step = -1
        self._robots: tuple[str, ...] = ()
        #: The robots of the last clock of the step before the newest one.
        self._settled: tuple[str, ...] = ()
        self._listed: set[str] = set()

    def liveliness(self, robot: str, alive: bool) -> None:
        if alive:
            self._live.add(robot)
        else:
            self._live.discard(robot)
            self._reported.discard(robot)

    def clock(self, clock: Clock) -> None:
        """Every clock received, repeats of a step included."""
        if clock.epoch != self._epoch:  # a restarted world counts its steps anew
            self._epoch, self._step = clock.epoch, -1
        if clock.step > self._step:
            self._settled, self._step = self._robots, clock.step
        if clock.step == self._step:
            self._robots = tuple(clock.robots)

    def joined(self, lockstep: bool) -> list[str]:
        """The robots new since the last call, in id order."""
        if lockstep:
            new = sorted(set(self._settled) - self._listed)
            self._listed = set(self._settled)
            return new
        new = sorted(self._live - self._reported)
        self._reported |= self._live
        return new
