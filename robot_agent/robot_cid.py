"""The robot's use of its Context Information Database: bids, continue/return checks, rows, retraining.

It ties the CID store, the current network (``ModelSlot``), the trainer thread and the planner together
for the agent. Every decision reads ``slot.model`` once, so a retrained network swapped in meanwhile is
never mixed with the old one. A ``Leg`` measures one stretch of work (a virtual task to a task start or
a station, or the real task) from simulated time, battery and odometer, and becomes one CID row.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
from dataclasses import dataclass

from protocol.messages import TaskLegs

from .cid.bidding import MIN_SPEED, BidResult, CheckResult, chain_bid, evaluate_leg, missing_requirements
from .cid.inference import ModelSlot
from .cid.store import CIDStore, Row
from .cid.trainer import Trainer, load_model

log = logging.getLogger("btfleet.robot.cid")

Point = tuple[float, float]


@dataclass
class Leg:
    """One stretch of work being measured: where and when it began, and its estimated path."""

    kind: str  # "real" or "virtual"
    start: Point
    goal: Point
    t0: float
    battery0: float
    odometer0: float
    d: float
    np: int
    requirements: tuple[str, ...] = ()

    def row(self, t: float, battery: float, odometer: float, outcome: str, goal: Point | None = None) -> Row:
        """The CID row of this leg ended now: dT minutes, dB %, V the average speed over it."""
        duration = max(t - self.t0, 0.0)
        speed = (odometer - self.odometer0) / duration if duration > 0 else 0.0
        end = goal or self.goal
        return Row(
            xI=self.start[0],
            yI=self.start[1],
            xF=end[0],
            yF=end[1],
            np=self.np,
            d=self.d,
            B=self.battery0,
            V=max(speed, 0.0),
            dT=duration / 60.0,
            dB=max(self.battery0 - battery, 0.0),
            kind=self.kind,
            outcome=outcome,
            t=t,
            TR=self.requirements,
        )


class RobotCID:
    """One robot's CID: ``bid``, ``can_reach`` along a route, ``can_return``, ``begin``/``store`` rows."""

    def __init__(
        self,
        planner,
        *,
        db: str = ":memory:",
        arch: str = "default",
        synthetic: str = "words",
        capabilities: tuple[str, ...] = (),
        default_speed: float = 0.5,
        threshold: float = 0.2,
        min_rows: int = 20,
        max_epochs: int = 100,
        seed: int = 0,
    ) -> None:
        self.planner = planner
        self.store = CIDStore(db)
        self.slot = ModelSlot(load_model(self.store, arch, synthetic))
        self.trainer = Trainer(self.slot, self.store, threshold=threshold, min_rows=min_rows, max_epochs=max_epochs,
                               seed=seed)  # fmt: skip
        self.capabilities = tuple(capabilities)
        #: The speed input of bids: the average speed of the last real task (seed 3.3.4).
        self.avg_speed = default_speed
        self.trained_at: float | None = None
        self.rows_written = 0
        #: Rows in the store (only ``store_row`` adds or replaces any): read every step, so not a query each time.
        self.rows = self.store.count()
        #: Static plans between fixed points, (xa, ya, xb, yb) rounded to 1 cm -> (d, np) or None.
        self._legs: dict[tuple, tuple[float, int] | None] = {}
        #: The bid's task leg (start -> goal on the static map) of recent announcements: a task auctioned
        #: again (a new round, a transfer) is not searched again. Exact: the static map never changes.
        self._task_plans = _StaticPlans(planner)

    def close(self) -> None:
        self.store.close()

    # Decisions ------------------------------------------------------------------------------------------
    def bid(self, position: Point, battery: float, start: Point, goal: Point, requirements,
            continue_speed: float | None = None, legs: TaskLegs | None = None) -> BidResult:  # fmt: skip
        """The BID for a task (three chained evaluations), with one model for all three.

        The first leg (``position`` to the start) is read off one distance field from ``position``
        (``Planner.leg_from``); the task's own legs come from the announcement (``legs``, computed once by
        its station) when they were computed for this robot's map and size, else from the planner.

        With ``continue_speed`` a finite BID also needs CanContinue to hold at the task's start (one
        virtual task from ``position`` through the start to the goal at that speed): a robot must not win a
        task its own check would give up at once. The two can disagree near the margin (three legs at the
        last task's speed against one leg at the cruising speed), and a paper-CID run re-auctioned one
        task thousands of times that way.
        """
        missing = missing_requirements(requirements, self.capabilities)
        if missing:
            return BidResult(math.inf, math.inf, math.inf, (), f"unmet requirements: {', '.join(missing)}")
        own = self._announced(legs)
        if own is None:
            task, home = self._task_plans.plan(start, goal, dynamic=False), self._task_plans.nearest_station(goal)
            own = (
                None if task is None else (task.d, task.np),
                None if home is None else (home.station, home.plan.d, home.plan.np),
            )
        to_start = self.planner.leg_from(position, start)
        if to_start is None:
            return BidResult(math.inf, math.inf, math.inf, (), "no path to the task start")
        task_leg, home_leg = own
        if task_leg is None:
            return BidResult(math.inf, math.inf, math.inf, (), "no path from the task start to its goal")
        if home_leg is None:
            return BidResult(math.inf, math.inf, math.inf, (), "no path from the task goal to a station")
        station, *home_path = home_leg
        model = self.slot.model
        result = chain_bid(model, (to_start, task_leg, tuple(home_path)), battery, max(self.avg_speed, MIN_SPEED),
                           station)  # fmt: skip
        if continue_speed is None or not math.isfinite(result.value):
            return result
        check = self._check(model, to_start[0] + task_leg[0], to_start[1] + task_leg[1], battery, continue_speed)
        if check.ok:
            return result
        return BidResult(math.inf, math.inf, math.inf, (), f"CanContinue would fail at the start: {check.reason}")

    def _announced(self, legs: TaskLegs | None):
        """The announcement's (task leg, (station, home leg)) if they hold for this planner, else None."""
        p = self.planner
        if legs is None or abs(legs.inflation_m - p.inflation) > 1e-6 or abs(legs.resolution_m - p.resolution) > 1e-9:
            return None
        if legs.home is not None and legs.station not in p.stations:
            return None  # a station this robot does not know: plan the way home itself
        task = None if legs.task is None else (legs.task.d, legs.task.np)
        home = None if legs.home is None else (legs.station, legs.home.d, legs.home.np)
        return task, home

    def prefetch(self, targets: list[Point]) -> None:
        """Ready the distance fields of these bid targets (task starts) before bidding on them."""
        self.planner.prefetch(targets)

    def bid_after(self, route: list[Point], battery: float, start: Point, goal: Point, requirements,
                  first_leg: tuple[float, int] | None = None, continue_speed: float | None = None,
                  legs: TaskLegs | None = None) -> BidResult:  # fmt: skip
        """The BID for a task queued after the current one (queue depth 1).

        One evaluation along the rest of the current task (``route``, from the pose to its goal), then the
        three chained evaluations from that goal with the battery predicted there. dT and dB (so the BID)
        include the rest of the current task; the legs are the queued task's own three.
        """
        rest = self.can_reach(route, battery, self.avg_speed, first_leg)
        if not rest.ok:
            reason = rest.reason or "the current task would use the battery up"
            return BidResult(math.inf, math.inf, math.inf, (), f"cannot queue it: {reason}")
        after = self.bid(route[-1], rest.final_battery, start, goal, requirements, continue_speed, legs)
        if not math.isfinite(after.value):
            return after
        dt, db = rest.dT + after.dT, rest.dB + after.dB
        return dataclasses.replace(after, value=dt * db, dT=dt, dB=db)

    def route(self, points: list[Point], first_leg: tuple[float, int] | None = None) -> tuple[float, int] | None:
        """Length and segment count of the static path through ``points``, or None if a stretch is blocked.

        ``first_leg`` replaces the plan of the first stretch (the path the robot already follows).
        Stretches between fixed points (the task's own sub-task points) are planned once and cached.
        """
        d, n = first_leg if first_leg is not None else (0.0, 0)
        for i, (a, b) in enumerate(itertools.pairwise(points)):
            if (i == 0 and first_leg is not None) or math.dist(a, b) < 1e-6:
                continue
            leg = self._leg(a, b, cache=i > 0)
            if leg is None:
                return None
            d, n = d + leg[0], n + leg[1]
        return d, n

    def _leg(self, a: Point, b: Point, cache: bool) -> tuple[float, int] | None:
        key = (round(a[0], 2), round(a[1], 2), round(b[0], 2), round(b[1], 2))
        if cache and key in self._legs:
            return self._legs[key]
        plan = self.planner.estimate(a, b)
        leg = None if plan is None else (plan.d, plan.np)
        if cache:
            if len(self._legs) >= 256:
                self._legs.pop(next(iter(self._legs)))
            self._legs[key] = leg
        return leg

    def can_reach(
        self, points: list[Point], battery: float, speed: float, first_leg: tuple[float, int] | None = None
    ) -> CheckResult:
        """CanContinue: one virtual task from the pose along the rest of the task; FB > 0 (seed 3.3.5)."""
        route = self.route(points, first_leg)
        if route is None:
            return CheckResult(False, -math.inf, math.inf, math.inf, "no path along the rest of the task")
        return self._check(self.slot.model, route[0], route[1], battery, speed, "continue")

    @staticmethod
    def _check(model, d: float, n: int, battery: float, speed: float, name: str = "continue") -> CheckResult:
        """One virtual task of (d, np): FB > 0 (seed 3.3.5)."""
        leg = evaluate_leg(model, name, d, n, battery, speed)
        reason = "" if leg.final_battery > 0 else f"predicted final battery {leg.final_battery:.1f} %"
        return CheckResult(leg.final_battery > 0, leg.final_battery, leg.dT, leg.dB, reason)

    def can_return(self, position: Point, battery: float, speed: float, station: Point | None = None) -> CheckResult:
        """CanReturn: one virtual task to ``station`` (default: the nearest by path); FB > 0."""
        if station is None:
            home = self.planner.station_leg(position)  # the station fields: a lookup and a walk
            if home is None:
                return CheckResult(False, -math.inf, math.inf, math.inf, "no path to any station")
            d, n = home[1], home[2]
        else:
            route = self.route([position, station])
            if route is None:
                return CheckResult(False, -math.inf, math.inf, math.inf, "no path to the station")
            d, n = route
        return self._check(self.slot.model, d, n, battery, speed, "return")

    def predict(self, d: float, np_: int, battery: float, speed: float) -> tuple[float, float]:
        return self.slot.model.predict(d, np_, battery, speed)

    # Rows ----------------------------------------------------------------------------------------------
    def begin(self, kind: str, start: Point, goal: Point, t: float, battery: float, odometer: float,
              requirements=(), via: list[Point] | None = None) -> Leg:  # fmt: skip
        """Start measuring a leg; its d and np come from the static plan now (the CID's estimate)."""
        route = self.route([start, *(via or []), goal]) or (math.dist(start, goal), 1)
        return Leg(kind, start, goal, t, battery, odometer, route[0], route[1], tuple(requirements))

    def store_row(self, row: Row) -> None:
        how = self.store.add(row)
        self.rows_written += 1
        self.rows = self.store.count()
        log.info(
            "CID row %s (%s %s): d %.1f m, np %d, B %.1f %%, V %.2f m/s -> dT %.3f min, dB %.2f %%",
            how, row.kind, row.outcome, row.d, row.np, row.B, row.V, row.dT, row.dB,
        )  # fmt: skip

    # Retraining ----------------------------------------------------------------------------------------
    def on_recharge(self) -> bool:
        """The recharge check (seed 3.3.6): start retraining on the worker thread if > 20 % rows are new."""
        started = self.trainer.on_recharge()
        if started:
            log.info("retraining the CID on %d rows (%.0f %% new)", self.store.count(), 100 * self.store.new_fraction())
        return started

    def swap(self, t: float, wait: bool, keep_alive=None) -> bool:
        """Swap a finished retraining in (``wait``: join the thread first, for a deterministic step;
        ``keep_alive`` is called about every second while waiting)."""
        while wait and keep_alive is not None and self.trainer.busy:
            self.trainer.join(1.0)
            keep_alive()
        if not self.trainer.swap_if_ready(wait=wait):
            if self.trainer.last_error:
                log.warning("CID retraining failed: %s", self.trainer.last_error)
                self.trainer.last_error = ""
            return False
        self.trained_at = t
        r = self.trainer.last_report
        if r is not None:
            log.info(
                "CID retrained on %d rows in %d epochs: test MAE dT %.3f -> %.3f min, dB %.3f -> %.3f %%",
                r.rows, r.epochs, r.test_mae_before[0], r.test_mae_after[0], r.test_mae_before[1], r.test_mae_after[1],
            )  # fmt: skip
        return True


class _StaticPlans:
    """The planner, with static (``dynamic=False``) plans read off distance fields (``Planner.estimate``)
    and remembered by their exact end points (LRU)."""

    def __init__(self, planner, size: int = 64) -> None:
        self.planner, self.size = planner, size
        self._plans: dict[tuple, object] = {}

    def plan(self, start: Point, goal: Point, *, dynamic: bool = True):
        if dynamic:
            return self.planner.plan(start, goal, dynamic=True)
        key = (*start, *goal)
        if key in self._plans:
            self._plans[key] = self._plans.pop(key)  # most recently used last
            return self._plans[key]
        plan = self.planner.estimate(start, goal)
        if len(self._plans) >= self.size:
            self._plans.pop(next(iter(self._plans)))
        self._plans[key] = plan
        return plan

    def nearest_station(self, point: Point):
        """The bid's third leg: the same for every round of a task, so remembered too (per station set)."""
        key = ("station", *point, *self.planner.stations.items())
        if key in self._plans:
            self._plans[key] = self._plans.pop(key)
            return self._plans[key]
        home = self.planner.nearest_station(point)
        if len(self._plans) >= self.size:
            self._plans.pop(next(iter(self._plans)))
        self._plans[key] = home
        return home
