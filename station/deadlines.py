"""Tasks that end instead of waiting forever: a goal robots keep getting stuck at, and requirements no live
robot meets.

- **Stuck at one goal.** Every new "stuck" help call (``HelpDesk.call`` opened a record) about a task of
  ours counts against the point the caller was heading for: the task's first GoTo not done yet (its goal
  once they all are). At ``AuctionConfig.stuck_limit`` calls for the same point the task fails with the
  reason, instead of going from robot to robot; progress moves the point on, and the count starts again.
- **Nobody can do it.** The station learns what each live robot can do from its ``RobotInfo.capabilities``
  (robots publish it when they join and every few seconds), and forgets a robot whose liveliness token went.
  A submission whose requirements no live robot meets is accepted with a warning to the submitter. A task
  not held by anyone whose requirements no live robot meets, while every live robot has said what it can do,
  fails once that has lasted ``AuctionConfig.unmet_deadline_s`` simulated seconds, with the capabilities
  and the robots' last CANNOT answers. With no robot alive nothing is counted: the fleet may not be up yet.

Counts and the start of a wait live in memory: after a restart they start again.
"""

from __future__ import annotations

from collections.abc import Iterable

from protocol.messages import GoTo, HelpCall, HelpReason, RobotInfo

from .auctioneer import Auctioneer
from .records import TaskEntry

#: Check waiting tasks against the live robots at most this often (simulated seconds).
CHECK_PERIOD_S = 1.0


def heading_for(entry: TaskEntry) -> tuple[float, float]:
    """The point a robot working on ``entry`` is driving to: its first GoTo not done, else its goal."""
    todo = next((s for s in entry.task.body if isinstance(s, GoTo) and not s.done), None)
    goal = entry.task.header.goal
    return (todo.x, todo.y) if todo is not None else (goal.x, goal.y)


class Capabilities:
    """What each live robot says it can do (``RobotInfo.capabilities``)."""

    def __init__(self) -> None:
        self.of: dict[str, frozenset[str]] = {}

    def heard(self, info: RobotInfo) -> None:
        self.of[info.robot] = frozenset(info.capabilities)

    def lost(self, robot: str) -> None:
        self.of.pop(robot, None)

    def unmet(self, requirements: Iterable[str], alive: Iterable[str]) -> str | None:
        """Why no live robot can do a task with ``requirements`` (one line), or None when one can or when
        some live robot has not said what it can do."""
        need, live = set(requirements), sorted(alive)
        if not need or not live or any(r not in self.of for r in live) or any(need <= self.of[r] for r in live):
            return None
        missing = sorted(c for c in need if not any(c in self.of[r] for r in live)) or sorted(need)
        what = ", ".join(missing) if len(missing) < len(need) or len(need) == 1 else f"all of {', '.join(missing)}"
        robots = "; ".join(f"{r}: {', '.join(sorted(self.of[r])) or 'none'}" for r in live)
        return f"no live robot has {what} (capabilities: {robots})"

    def warning(self, requirements: list[str], alive: Iterable[str], station: str) -> str:
        """What the submitter of a task with ``requirements`` should hear now, or ``""``."""
        if not requirements:
            return ""
        live = sorted(alive)
        if not live:
            return f"no robot is alive yet, so station {station} cannot tell whether one has {', '.join(requirements)}"
        why = self.unmet(requirements, live)
        if why is not None:
            return why
        silent = [r for r in live if r not in self.of]
        if silent and not any(set(requirements) <= self.of[r] for r in live if r in self.of):
            unheard = ", ".join(silent)
            return f"no live robot known to station {station} has {', '.join(requirements)} ({unheard}: not heard yet)"
        return ""


class Deadlines:
    """Ends the tasks of one auctioneer that cannot be done (see the module docstring)."""

    def __init__(self, auction: Auctioneer) -> None:
        self.auction = auction
        self.capabilities = Capabilities()
        #: (task id, point) -> the robots whose stuck help calls named it, in order.
        self.stuck: dict[tuple[str, tuple[float, float]], list[str]] = {}
        #: task id -> since when no live robot meets its requirements.
        self.unmet_since: dict[str, float] = {}
        self._checked_at = -1e18

    def warning(self, requirements: list[str], station: str) -> str:
        return self.capabilities.warning(requirements, self.auction.alive, station)

    def help_call(self, call: HelpCall) -> None:
        """A new help call (``HelpDesk.call`` opened a record): a task stuck at one point too often fails."""
        a, limit = self.auction, self.auction.config.stuck_limit
        if call.reason != HelpReason.STUCK or not limit:
            return
        # the task the call names (another station's counts there), else the one the caller works on
        entry = a.tasks.get(call.task_id) if call.task_id else next(iter(a.held_by(call.robot)), None)
        if entry is None or entry.terminal:
            return
        point = heading_for(entry)
        robots = self.stuck.setdefault((entry.id, point), [])
        robots.append(call.robot)
        if len(robots) >= limit:
            a.give_up(
                entry.id,
                f"{len(robots)} stuck help calls on the way to ({point[0]:g}, {point[1]:g}) ({', '.join(robots)}): "
                f"robots cannot get there (--stuck-limit {limit})",
            )
            self.stuck = {k: v for k, v in self.stuck.items() if k[0] != entry.id}

    def tick(self, t: float) -> None:
        """Fail the waiting tasks whose requirements no live robot has met for ``unmet_deadline_s``."""
        a, deadline = self.auction, self.auction.config.unmet_deadline_s
        if not deadline or t - self._checked_at < CHECK_PERIOD_S:
            return
        self._checked_at = t
        waiting = [e for e in a.tasks.values() if e.task.header.requirements and not e.held and not e.terminal]
        self.unmet_since = {e.id: self.unmet_since[e.id] for e in waiting if e.id in self.unmet_since}
        for entry in waiting:
            why = self.capabilities.unmet(entry.task.header.requirements, a.alive)
            if why is None:
                self.unmet_since.pop(entry.id, None)
                continue
            since = self.unmet_since.setdefault(entry.id, t)
            if t - since >= deadline:
                answers = a.answers.get(entry.id)
                del self.unmet_since[entry.id]
                why = f"{why} for {t - since:.0f} s (--unmet-deadline {deadline:g})"
                a.give_up(entry.id, why + (f"; last answers: {answers}" if answers else ""))
