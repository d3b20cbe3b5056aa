"""The robot's own checks, asked by the tree's condition leaves: Perception, CanContinue, CanReturn.

Perception fails on no or stale state, an empty battery or a robot that wants to move and cannot; the CID
checks (seed 3.3.5) predict the final battery along the rest of the task or to the nearest station, at the
cruising speed (``CruiseSpeed``) or, with ``check_speed = current``, this tick's. A check that fails says
why in ``RobotFacts.why`` (CallHelp sends it).
A CID check is recomputed only when what it depends on changed (``Recheck``): the route (a new task, a
sub-task done), the robot moved more than ``MOVE_M``, its battery changed more than ``BATTERY_PCT`` or its
cruising speed more than ``SPEED_REL``, or ``check_period_s`` passed; CanReturn reads the station fields
(``Planner.station_leg``: a lookup and a walk, no search). A tick must not cost a plan. With
``check_period_s = 0`` (the seed profile) both are computed on every tick.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from protocol.messages import HelpReason

from .bt import FAILURE, SUCCESS, Blackboard
from .config import RobotConfig
from .context import RobotFacts, RouteLeg
from .driver import Driver
from .robot_cid import RobotCID

log = logging.getLogger("btfleet.robot")

#: A CID check is recomputed when the robot moved this far (m) since it was computed,
MOVE_M = 1.0
#: or its battery changed by this much (percentage points),
BATTERY_PCT = 0.5
#: or its cruising speed by this fraction.
SPEED_REL = 0.05


@dataclass
class CruiseSpeed:
    """How fast the robot drives: the CID's V for CanContinue and CanReturn ("the current speed", seed 3.3.5).

    The raw reading dips whenever the robot accelerates, turns on the spot or gives way, and the CID,
    trained on 0.1-0.5 m/s, extrapolates wildly below that: a robot turning at 0.06 m/s "could not
    continue" a task it had just won. So the reading is smoothed over ``tau_s`` of driving (standing does
    not count), starting from the last task's average, and never taken below ``floor``.
    """

    tau_s: float = 10.0
    floor: float = 0.1
    moving: float = 0.05
    smoothed: float | None = None

    def update(self, v: float, dt: float, start: float) -> None:
        if v <= self.moving:
            return
        k = min(1.0, dt / self.tau_s)
        before = start if self.smoothed is None else self.smoothed
        self.smoothed = before + k * (v - before)

    def value(self, fallback: float) -> float:
        return max(self.smoothed if self.smoothed is not None else fallback, self.floor)


class Checks:
    """Perception, CanContinue and CanReturn for one robot; they write ``facts.why`` when they fail."""

    def __init__(self, facts: RobotFacts, cfg: RobotConfig, cid: RobotCID, driver: Driver,
                 blackboard: Blackboard) -> None:  # fmt: skip
        self.facts = facts
        self.cfg = cfg
        self.cid = cid
        self.driver = driver
        self.blackboard = blackboard
        self.cruise = CruiseSpeed()
        #: name -> (key, (time, x, y, battery, speed) when computed, result)
        self._cache: dict[str, tuple[Any, tuple[float, ...], Any]] = {}
        self.recomputed = 0
        self._stuck_ref: tuple[float, float, float] | None = None
        self._stuck_until = -math.inf

    # Perception ----------------------------------------------------------------------------------------
    def perceive(self) -> int:
        """Perception: this tick's state must be there, fresh, and the robot able to move."""
        f = self.facts
        st = f.body.state
        if st is None:
            f.why = (HelpReason.PERCEPTION, "no state from the platform")
        elif f.now - st.stamp > self.cfg.stale_s:
            f.why = (HelpReason.PERCEPTION, f"state is {f.now - st.stamp:.1f} s old")
        elif st.immobile and not st.docked:
            f.why = (HelpReason.IMMOBILE, f"cannot move: battery {st.battery_pct:.1f} %")
        elif f.now < self._stuck_until:
            f.why = (HelpReason.STUCK, f"could not move 0.5 m in {self.cfg.stuck_s:g} s")
        else:
            return SUCCESS
        return FAILURE

    def watch_motion(self, cmd_last: tuple[float, float]) -> None:
        """A robot that keeps trying to drive but stays within 0.5 m for ``stuck_s`` cannot move.

        Trying means commanding motion (``cmd_last``, the last step's command) or having a drive under way:
        a boxed-in robot mostly stands and replans, which must count too."""
        f = self.facts
        st = f.body.state
        if st is None or f.now < self._stuck_until:
            return
        driving = self.driver.underway and self.driver.stepped_at >= f.now - 2 * f.dt
        wants = abs(cmd_last[0]) > 0.05 or driving
        here = (st.pose.x, st.pose.y)
        ref = self._stuck_ref
        if not wants or ref is None or math.dist(here, ref[:2]) > 0.5:
            self._stuck_ref = (*here, f.now) if wants else None
            return
        if f.now - ref[2] > self.cfg.stuck_s:
            log.warning("stuck at (%.2f, %.2f) for %g s", *here, self.cfg.stuck_s)
            self._stuck_until = f.now + self.cfg.stuck_s
            self._stuck_ref = None

    # The CID's inputs ---------------------------------------------------------------------------------
    def speed(self) -> float:
        """The CID's V for CanContinue and CanReturn: ``CruiseSpeed``, or with ``check_speed = current`` this
        tick's reading (the seed's "current robot speed"), floored at the slowest speed of the synthetic data."""
        if self.cfg.check_speed == "current":
            st = self.facts.body.state
            return max(abs(st.velocity.v) if st is not None else 0.0, self.cruise.floor)
        return self.cruise.value(self.cid.avg_speed)

    def gate_speed(self) -> float | None:
        """The speed of the bid-time CanContinue gate (``RobotCID.bid``), None without the gate (``bid_gate``)."""
        return self.speed() if self.cfg.bid_gate else None

    def track_speed(self) -> None:
        st = self.facts.body.state
        if st is not None:
            self.cruise.update(abs(st.velocity.v), self.facts.dt, self.cid.avg_speed)

    def route_leg(self) -> RouteLeg:
        """The rest of the task's route from the pose, and the length of the path being followed on it."""
        a, here = self.facts.assignment, self.facts.position()
        route = a.route_from(here) if a is not None else [here]
        following = self.driver.remaining(self.facts.body.pose(), route[1]) if len(route) > 1 else None
        return route, following

    # CanContinue, CanReturn ---------------------------------------------------------------------------
    def forget(self, name: str) -> None:
        """Drop a cached check (``continue``: a new commitment; ``return``: a station moved)."""
        self._cache.pop(name, None)

    def _check(self, name: str, key: tuple, compute: Callable[[], Any]) -> Any:
        """A CID check, recomputed when ``key`` changed, the robot moved ``MOVE_M``, its battery changed
        ``BATTERY_PCT``, its speed ``SPEED_REL``, or ``check_period_s`` passed since it was computed."""
        f = self.facts
        x, y = f.position()
        at = (f.now, x, y, f.battery(), self.speed())
        cached = self._cache.get(name)
        if cached is None or cached[0] != key or _changed(cached[1], at, self.cfg.check_period_s):
            cached = (key, at, compute())
            self._cache[name] = cached
            self.recomputed += 1
            fb = getattr(cached[2], "final_battery", None)
            if fb is not None:  # the CID's predicted final battery, for monitors (CanContinue.FB)
                self.blackboard[f"Can{name.capitalize()}.FB"] = round(fb, 1)
        return cached[2]

    def _can_reach_goal(self):
        route, following = self.route_leg()
        return self.cid.can_reach(route, self.facts.battery(), self.speed(), following)

    def can_continue(self) -> bool:
        """CanContinue: FB > 0 along the rest of the task; with ``continue_latch``, once false it stays false
        for this task (without it, it is asked again on every tick and a transfer under way is abandoned
        when it holds again: ``Transfer.halt``)."""
        f = self.facts
        a = f.assignment
        if a is None or a.task is None:
            return True
        if f.cannot_continue == a.auction_id and self.cfg.continue_latch:
            f.why = (HelpReason.BATTERY, f.continue_reason)
            return False
        done = sum(s.done for s in a.task.body)
        result = self._check("continue", (a.auction_id, done), self._can_reach_goal)
        if result.ok and f.cannot_continue == a.auction_id:
            f.cannot_continue = None  # not latched: it can continue again
        if not result.ok:
            f.cannot_continue = a.auction_id
            if self.cfg.bid_gate:  # the other bid-time gate: no bid for it until docked (``Bidder._answer``)
                f.gave_up[a.task_id] = f.now
            f.continue_reason = result.reason
            f.why = (HelpReason.BATTERY, result.reason)
            log.info("cannot continue %s: %s", a.task_id, result.reason)
        return result.ok

    def can_return(self) -> bool:
        """CanReturn: FB > 0 on the way to the nearest station (true while docked)."""
        f = self.facts
        if f.body.docked():
            return True
        result = self._check("return", (), lambda: self.cid.can_return(f.position(), f.battery(), self.speed()))
        if not result.ok:
            f.why = (HelpReason.CANNOT_RETURN, result.reason)
        return result.ok


def _changed(then: tuple[float, ...], now: tuple[float, ...], period_s: float) -> bool:
    """Whether a check computed at ``then`` (time, x, y, battery, speed) is stale at ``now``."""
    t0, x0, y0, b0, v0 = then
    t, x, y, b, v = now
    return (
        t - t0 >= period_s
        or (x - x0) ** 2 + (y - y0) ** 2 > MOVE_M**2
        or abs(b - b0) > BATTERY_PCT
        or abs(v - v0) > SPEED_REL * max(v0, 1e-9)
    )
