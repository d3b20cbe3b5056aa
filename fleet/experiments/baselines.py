"""Allocation quality on true path costs: centralized optimum (a), greedy nearest idle robot (b), and a
scorer for the allocation a fleet actually made.

Two families of heuristics in the same model say how far a better auction could go (``bench/alloc_policies.py``):
``auction_model`` (one task at a time to the robot that would finish it first, with a queue of some depth,
optionally re-auctioning queued tasks when a robot frees) and ``insertion`` (every task inserted at its best
place in some robot's whole route, knowing all tasks at once).

Path model: a robot drives its planner's static-map shortest path from where it is to a task's start, then
to its goal, then on to its next task; routes are open (no return to a station). Times are distances over
one effective speed measured in the simulation, so makespans compare allocations, not driving.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from robot_agent.planning import Planner

Point = tuple[float, float]


@dataclass(frozen=True)
class Instance:
    """Robot starts, tasks (start, goal), and the path lengths between them (metres)."""

    robots: list[str]
    starts: list[Point]
    tasks: list[tuple[Point, Point]]
    reach: np.ndarray  # (R, T): robot start -> task start
    link: np.ndarray  # (T, T): task i goal -> task j start
    leg: np.ndarray  # (T,): task start -> goal


def build_instance(planner: Planner, layout: dict[str, Any]) -> Instance:
    """Path lengths for a run's ``layout.json`` (robots' starts, tasks as submitted)."""
    robots = [r["id"] for r in layout["robots"]]
    starts = [tuple(r["start"][:2]) for r in layout["robots"]]
    tasks = [(tuple(t["start"]), tuple(t["goal"])) for t in layout["tasks"]]

    def dist(a: Point, b: Point) -> float:
        plan = planner.plan(a, b, dynamic=False)
        if plan is None:
            raise ValueError(f"no path from {a} to {b} on the map")
        return float(plan.d)

    reach = np.array([[dist(s, t[0]) for t in tasks] for s in starts]).reshape(len(starts), len(tasks))
    link = np.array(
        [[0.0 if i == j else dist(ti[1], tj[0]) for j, tj in enumerate(tasks)] for i, ti in enumerate(tasks)]
    )
    leg = np.array([dist(t[0], t[1]) for t in tasks])
    return Instance(robots, starts, tasks, reach, link.reshape(len(tasks), len(tasks)), leg)


@dataclass(frozen=True)
class Plan:
    """Routes (task indices per robot) and their figures in the path model."""

    method: str
    routes: list[list[int]]
    distance_m: float
    makespan_m: float  # the longest route, metres
    bound_distance_m: float = float("nan")
    bound_makespan_m: float = float("nan")
    note: str = ""


def route_lengths(inst: Instance, routes: list[list[int]]) -> list[float]:
    return [_route_length(inst, r, route) for r, route in enumerate(routes)]


def _route_length(inst: Instance, r: int, route: list[int]) -> float:
    """Robot ``r``'s start to its first task, then each task's leg and the link to the next (metres)."""
    total, prev = 0.0, None
    for j in route:
        total += (inst.reach[r, j] if prev is None else inst.link[prev, j]) + inst.leg[j]
        prev = j
    return total


def _plan(inst: Instance, method: str, routes: list[list[int]], **kw) -> Plan:
    lengths = route_lengths(inst, routes)
    return Plan(method, routes, float(sum(lengths)), float(max(lengths, default=0.0)), **kw)


def distance_bound(inst: Instance) -> float:
    """Assignment relaxation: each task has one predecessor (a robot start or another task's goal), each used once."""
    from scipy.optimize import linear_sum_assignment

    n_t = inst.reach.shape[1]
    cost = np.vstack([inst.reach, inst.link + np.diag(np.full(n_t, 1e9))])  # (R + T, T)
    rows, cols = linear_sum_assignment(cost.T)
    return float(cost.T[rows, cols].sum() + inst.leg.sum())


def makespan_bound(inst: Instance, dist_lb: float) -> float:
    """The farthest task from its nearest robot, and the average route of any optimal-distance plan."""
    single = float(np.max(inst.reach.min(axis=0) + inst.leg)) if inst.leg.size else 0.0
    return max(single, dist_lb / len(inst.robots))


def hungarian(inst: Instance) -> list[Plan]:
    """One task per robot: the min-sum assignment (exact) and the bottleneck assignment (exact, min makespan)."""
    from scipy.optimize import linear_sum_assignment

    cost = inst.reach + inst.leg[None, :]
    rows, cols = linear_sum_assignment(cost)
    routes = [[] for _ in inst.robots]
    for r, t in zip(rows, cols, strict=True):
        routes[r].append(int(t))
    best = _plan(inst, "optimal", routes)
    # bottleneck: the smallest threshold under which a complete assignment exists
    for th in np.unique(cost):
        masked = np.where(cost <= th, 0.0, 1.0)
        r2, c2 = linear_sum_assignment(masked)
        if masked[r2, c2].sum() == 0:
            sub = np.where(cost <= th, cost, 1e9)
            r3, c3 = linear_sum_assignment(sub)  # min distance among the min-makespan assignments
            routes2 = [[] for _ in inst.robots]
            for r, t in zip(r3, c3, strict=True):
                routes2[r].append(int(t))
            fast = _plan(inst, "optimal-makespan", routes2)
            break
    exact = {"bound_distance_m": best.distance_m, "bound_makespan_m": fast.makespan_m, "note": "Hungarian, exact"}
    return [
        Plan(best.method, best.routes, best.distance_m, best.makespan_m, **exact),
        Plan(fast.method, fast.routes, fast.distance_m, fast.makespan_m, **exact),
    ]


def vrp(inst: Instance, time_limit_s: float) -> list[Plan]:
    """Several tasks per robot: OR-tools routing, min total distance and min makespan, each within ``time_limit_s``."""
    dist_lb = distance_bound(inst)
    span_lb = makespan_bound(inst, dist_lb)
    out = []
    for method, span_weight in (("optimal", 0), ("optimal-makespan", 1000)):
        routes = _solve_vrp(inst, time_limit_s, span_weight)
        out.append(_plan(inst, method, routes, bound_distance_m=dist_lb, bound_makespan_m=span_lb, note="OR-tools"))
    return out


def _solve_vrp(inst: Instance, time_limit_s: float, span_weight: int) -> list[list[int]]:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n_r, n_t = inst.reach.shape
    # nodes: 0 the common open end, 1..R robot starts, R+1..R+T tasks (arriving at a task pays reach/link + leg)
    n = 1 + n_r + n_t
    cm = np.zeros((n, n), dtype=np.int64)
    big = 10**9
    for i in range(n):
        for j in range(n):
            if j == 0 or i == j:
                continue
            if j <= n_r:
                cm[i, j] = big  # never drive into another robot's start
            elif i == 0:
                cm[i, j] = big
            elif i <= n_r:
                cm[i, j] = round(100 * (inst.reach[i - 1, j - 1 - n_r] + inst.leg[j - 1 - n_r]))
            else:
                cm[i, j] = round(100 * (inst.link[i - 1 - n_r, j - 1 - n_r] + inst.leg[j - 1 - n_r]))
    manager = pywrapcp.RoutingIndexManager(n, n_r, list(range(1, n_r + 1)), [0] * n_r)
    routing = pywrapcp.RoutingModel(manager)

    def cost(a: int, b: int) -> int:
        return int(cm[manager.IndexToNode(a), manager.IndexToNode(b)])

    cb = routing.RegisterTransitCallback(cost)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    if span_weight:
        routing.AddDimension(cb, 0, big, True, "distance")
        routing.GetDimensionOrDie("distance").SetGlobalSpanCostCoefficient(span_weight)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(100, int(1000 * time_limit_s)))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        raise RuntimeError("OR-tools found no routing solution")
    routes = []
    for v in range(n_r):
        idx, route = routing.Start(v), []
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if node > n_r:
                route.append(node - 1 - n_r)
            idx = sol.Value(routing.NextVar(idx))
        routes.append(route)
    return routes


def optimal(inst: Instance, time_limit_s: float) -> list[Plan]:
    """(a): exact Hungarian when every robot gets one task, OR-tools otherwise."""
    n_r, n_t = inst.reach.shape
    return hungarian(inst) if n_t == n_r else vrp(inst, time_limit_s)


def greedy(inst: Instance) -> Plan:
    """(b): tasks in submission order; each goes to the nearest idle robot (by path), waiting for one if none is."""
    n_r, n_t = inst.reach.shape
    free_at = np.zeros(n_r)  # metres of driving done, as time
    where: list[int | None] = [None] * n_r  # last task done, None = still at the start
    routes: list[list[int]] = [[] for _ in range(n_r)]
    for j in range(n_t):
        now = float(free_at.min())
        idle = [r for r in range(n_r) if free_at[r] <= now + 1e-9]

        to_start = {r: float(inst.reach[r, j] if where[r] is None else inst.link[where[r], j]) for r in idle}
        r = min(idle, key=to_start.__getitem__)
        free_at[r] = now + to_start[r] + inst.leg[j]
        where[r] = j
        routes[r].append(j)
    return _plan(inst, "greedy", routes)


def auction_model(inst: Instance, queue: int, reauction: bool = False) -> Plan:
    """An idealized auction in the path model: no messages, no conflicts, every task known at time 0.

    While some robot has room (its task under way plus ``queue`` more), the (robot, task) pair that would
    finish soonest is awarded: the robot's BID chains after what it holds, and BID = dB x dT grows with
    that time for identical robots. Otherwise time moves to the next completion. ``reauction``: when a
    robot frees, every queued task (not started) goes back to auction.
    """
    n_r, _ = inst.reach.shape
    held: list[list[tuple[float, int]]] = [[] for _ in range(n_r)]  # (finish time, task), in order
    routes: list[list[int]] = [[] for _ in range(n_r)]
    open_ = set(range(inst.leg.size))
    now = 0.0

    def finish(r: int, j: int) -> float:
        last = held[r][-1] if held[r] else None
        before, d = (last[0], inst.link[last[1], j]) if last else (now, _reach(inst, routes[r], r, j))
        return max(before, now) + d + inst.leg[j]

    while open_:
        room = [r for r in range(n_r) if len(held[r]) < 1 + queue]
        if room:
            _, r, j = min((finish(r, j), r, j) for r in room for j in sorted(open_))
            held[r].append((finish(r, j), j))
            routes[r].append(j)
            open_.discard(j)
            continue
        now = min(h[0][0] for h in held if h)
        for r in range(n_r):
            held[r] = [x for x in held[r] if x[0] > now + 1e-9]
            if reauction and len(held[r]) > 1:
                for _, j in held[r][1:]:
                    routes[r].remove(j)
                    open_.add(j)
                held[r] = held[r][:1]
    name = f"auction model, queue {queue}" + (", re-auction" if reauction else "")
    return _plan(inst, name, routes)


def _reach(inst: Instance, route: list[int], r: int, j: int) -> float:
    return float(inst.reach[r, j] if not route else inst.link[route[-1], j])


def insertion(inst: Instance, objective: str) -> Plan:
    """Sequential insertion with every task known: the (task, robot, place) that raises ``objective``
    least goes in first. ``"sum"``: the robot's route length grows least (total distance); ``"max"``:
    the robot's route is shortest afterwards (makespan)."""
    if objective not in ("sum", "max"):
        raise ValueError(f"objective must be 'sum' or 'max', not {objective!r}")
    n_r = inst.reach.shape[0]
    routes: list[list[int]] = [[] for _ in range(n_r)]
    open_ = set(range(inst.leg.size))
    while open_:
        lengths = route_lengths(inst, routes)
        best = None
        for j in sorted(open_):
            for r in range(n_r):
                for at in range(len(routes[r]) + 1):
                    cand = [*routes[r][:at], j, *routes[r][at:]]
                    new = _route_length(inst, r, cand)
                    cost = new - lengths[r] if objective == "sum" else new
                    if best is None or cost < best[0]:
                        best = (cost, r, cand)
        _, r, cand = best
        routes[r] = cand
        open_.difference_update(cand)
    return _plan(inst, f"insertion, {'total distance' if objective == 'sum' else 'makespan'}", routes)


def scored(inst: Instance, method: str, routes: list[list[int]]) -> Plan:
    """The path-model figures of an allocation a fleet made (routes from its completion order)."""
    return _plan(inst, method, routes)


def fleet_routes(inst: Instance, summary: dict[str, Any], index: dict[str, int]) -> list[list[int]]:
    """Each robot's tasks in completion order; ``index`` maps task ids to submission indices."""
    order: dict[str, list] = {}
    for res in summary.get("task_results", []):
        if res.get("state") == "completed" and res.get("robot") in inst.robots and res["task_id"] in index:
            order.setdefault(res["robot"], []).append((res.get("completed_t") or math.inf, res["task_id"]))
    return [[index[t] for _, t in sorted(order.get(robot, []))] for robot in inst.robots]
