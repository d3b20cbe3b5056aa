"""Bids and continue/return checks from the CID (seed 3.3.4 and 3.3.5).

A bid chains three evaluations, each a path (d, np) plus the battery left by the one before:

1. a virtual task from the robot to the task start, with the current battery B;
2. the real task from start to goal, with B_i = FB_i = B - dB_i;
3. a virtual task from the goal to the nearest station, with B_t = FB_t = B_i - dB_t.

A leg whose final battery would be negative has dB = +inf. dT and dB are the sums of the legs and
BID = dB x dT, so less is better. Unmet requirements, an unreachable leg or an infinite dB give
an infinite BID, sent as an explicit "cannot" bid. The speed input is the robot's average speed
over its last task (floored at ``min_speed``, the slowest speed the network was trained on).

Continue/return evaluates one virtual task from the current pose to the task goal (or the
station) at the current speed; the answer is FB > 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

from protocol.messages import BidKind, Evaluation

from .inference import CIDModel

Point = tuple[float, float]
INF = math.inf
#: Below this the network is extrapolating (the synthetic data spans 0.1-0.5 m/s).
MIN_SPEED = 0.1


class PathLike(Protocol):
    np: int
    d: float


class StationPathLike(Protocol):
    station: str
    plan: PathLike


class PathEstimator(Protocol):
    """What bidding needs from the planner (``robot_agent.planning.Planner`` provides it)."""

    def plan(self, start: Point, goal: Point, *, dynamic: bool = True) -> PathLike | None: ...

    def nearest_station(self, point: Point) -> StationPathLike | None: ...


@dataclass(frozen=True)
class Leg:
    """One evaluation: path inputs, battery in, predicted (dT, dB), battery out."""

    name: str
    d: float
    np: int
    battery_in: float
    dT: float
    dB: float  # +inf when the final battery would be negative
    final_battery: float


@dataclass(frozen=True)
class BidResult:
    """A robot's answer to one announcement, ready for ``protocol.messages.Bid``."""

    value: float
    dT: float
    dB: float
    legs: tuple[Leg, ...]
    reason: str = ""
    station: str | None = None

    @property
    def kind(self) -> BidKind:
        return BidKind.BID if math.isfinite(self.value) else BidKind.CANNOT

    @property
    def evaluations(self) -> list[Evaluation]:
        """The three legs as wire evaluations (dT minutes, dB %)."""
        return [Evaluation(dT=leg.dT, dB=leg.dB) for leg in self.legs]


@dataclass(frozen=True)
class CheckResult:
    """A continue/return answer: ``ok`` is FB > 0."""

    ok: bool
    final_battery: float
    dT: float
    dB: float
    reason: str = ""


def evaluate_leg(model: CIDModel, name: str, d: float, np_: int, battery: float, speed: float) -> Leg:
    """One CID evaluation with the seed's rule: FB = B - dB, and dB = +inf when FB < 0."""
    if not math.isfinite(battery):
        return Leg(name, d, np_, battery, INF, INF, -INF)
    dt, db = model.predict(d, np_, battery, speed)
    fb = battery - db
    return Leg(name, d, np_, battery, dt, db if fb >= 0 else INF, fb if fb >= 0 else -INF)


def missing_requirements(requirements: Iterable[str], capabilities: Iterable[str]) -> list[str]:
    return sorted(set(requirements) - set(capabilities))


def compute_bid(
    model: CIDModel,
    planner: PathEstimator,
    *,
    position: Point,
    battery: float,
    speed: float,
    start: Point,
    goal: Point,
    requirements: Iterable[str] = (),
    capabilities: Iterable[str] = (),
    min_speed: float = MIN_SPEED,
) -> BidResult:
    """The robot's BID for a task from ``start`` to ``goal`` (seed 3.3.4).

    ``model`` should be read from the robot's ``ModelSlot`` once by the caller, so the three legs
    use the same network even if a retrained one is swapped in meanwhile. Paths come from the
    static map (``dynamic=False``).
    """
    missing = missing_requirements(requirements, capabilities)
    if missing:
        return BidResult(INF, INF, INF, (), f"unmet requirements: {', '.join(missing)}")
    v = max(speed, min_speed)
    to_start = planner.plan(position, start, dynamic=False)
    if to_start is None:
        return BidResult(INF, INF, INF, (), "no path to the task start")
    task = planner.plan(start, goal, dynamic=False)
    if task is None:
        return BidResult(INF, INF, INF, (), "no path from the task start to its goal")
    home = planner.nearest_station(goal)
    if home is None:
        return BidResult(INF, INF, INF, (), "no path from the task goal to a station")
    paths = ((to_start.d, to_start.np), (task.d, task.np), (home.plan.d, home.plan.np))
    return chain_bid(model, paths, battery, v, home.station)


def chain_bid(model: CIDModel, paths, battery: float, speed: float, station: str | None) -> BidResult:
    """The three chained evaluations of a bid from its legs' (d, np): to the start, the task, to the station.

    Each leg starts with the battery the one before it leaves (seed 3.3.4); ``speed`` is already floored.
    """
    legs = []
    b = battery
    for name, (d, np_) in zip(("to_start", "task", "to_station"), paths, strict=True):
        leg = evaluate_leg(model, name, d, np_, b, speed)
        legs.append(leg)
        b = leg.final_battery
    return _total(tuple(legs), station)


def _total(legs: tuple[Leg, ...], station: str | None) -> BidResult:
    dt = sum(leg.dT for leg in legs)
    db = sum(leg.dB for leg in legs)
    value = db * dt if math.isfinite(db) else INF
    reason = "" if math.isfinite(value) else f"battery would run out on the {_first_short(legs)} leg"
    return BidResult(value, dt, db, legs, reason, station)


def _first_short(legs: tuple[Leg, ...]) -> str:
    return next((leg.name for leg in legs if not math.isfinite(leg.dB)), "?")


def can_reach(
    model: CIDModel,
    planner: PathEstimator,
    *,
    position: Point,
    target: Point,
    battery: float,
    speed: float,
    min_speed: float = MIN_SPEED,
) -> CheckResult:
    """CanContinue (target = task goal) and CanReturn (target = station): FB > 0 (seed 3.3.5)."""
    path = planner.plan(position, target, dynamic=False)
    if path is None:
        return CheckResult(False, -INF, INF, INF, "no path to the target")
    leg = evaluate_leg(model, "check", path.d, path.np, battery, max(speed, min_speed))
    return CheckResult(leg.final_battery > 0, leg.final_battery, leg.dT, leg.dB)


def can_return(
    model: CIDModel,
    planner: PathEstimator,
    *,
    position: Point,
    battery: float,
    speed: float,
    min_speed: float = MIN_SPEED,
) -> CheckResult:
    """CanReturn to the nearest station (by path) from ``position``."""
    home = planner.nearest_station(position)
    if home is None:
        return CheckResult(False, -INF, INF, INF, "no path to a station")
    leg = evaluate_leg(model, "check", home.plan.d, home.plan.np, battery, max(speed, min_speed))
    return CheckResult(leg.final_battery > 0, leg.final_battery, leg.dT, leg.dB)


def average_speed(distance_m: float, duration_s: float, fallback: float) -> float:
    """The average linear speed over the last task, or ``fallback`` before the first one."""
    return distance_m / duration_s if duration_s > 0 and distance_m > 0 else fallback
