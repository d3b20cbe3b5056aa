"""Planner and bid speed: p95 plan time and p95 time per bid announcement (3 paths + 3 CID evaluations).

Maps: a 50 m x 50 m test map at 0.1 m with seeded obstacles built here, and the Nav2 warehouse map
from the shared maps folder (planned at 0.1 m). ``plan`` is ``Planner.plan`` (the exact search the
robot drives on). A bid is what a robot does per announcement (``RobotCID.bid``): the two static
legs read off distance fields (``Planner.estimate``), the third from the station fields, then three
chained CID evaluations. It is timed twice per announcement: *cold*, the robot computes the task
start's field itself (the first robot of a fleet to bid), and *warm*, the field is already there (every
other robot, and every later round: ``btfleet run`` shares fields through a directory). Peer: a
textbook heapq A* in pure Python on the same inflated grid, on a few of the same pairs, as a speed
ratio measured in this run (it also checks that both find the same optimal length). Times are wall
clock; CPU time is reported too, because a shared machine's load inflates wall-clock percentiles.

    python bench/plan.py [PAIRS=200] [PEER_PAIRS=6]

Last line: JSON.
"""

from __future__ import annotations

import heapq
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from protocol.messages import PathLeg, TaskLegs  # noqa: E402
from robot_agent.cid.bidding import compute_bid  # noqa: E402
from robot_agent.cid.inference import packaged  # noqa: E402
from robot_agent.planning import GridMap, Planner, load_ros_map  # noqa: E402
from robot_agent.planning.fields import FieldCache  # noqa: E402
from robot_agent.robot_cid import RobotCID, _StaticPlans  # noqa: E402


def test_map(seed: int = 0) -> GridMap:
    """50 m x 50 m at 0.1 m: border walls, shelf rows, random boxes and two long walls with doors."""
    rng = np.random.default_rng(seed)
    g = np.zeros((500, 500), dtype=bool)
    g[:2, :] = g[-2:, :] = g[:, :2] = g[:, -2:] = True
    for _ in range(45):
        h, w = rng.integers(5, 40, size=2)
        r, c = rng.integers(10, 490 - h), rng.integers(10, 490 - w)
        g[r : r + h, c : c + w] = True
    for row in (120, 360):
        g[row : row + 3, 20:480] = True
        for door in rng.integers(40, 460, size=3):
            g[row : row + 3, door : door + 15] = False
    return GridMap(g, 0.1, -25.0, -25.0, "test-50m")


def textbook_astar(free: np.ndarray, s: tuple[int, int], t: tuple[int, int]) -> float:
    """The peer: heapq A* with the octile heuristic, no corner cutting, one cell at a time."""
    h, w = free.shape
    sq2 = math.sqrt(2)
    moves = [
        (0, 1, 1.0),
        (0, -1, 1.0),
        (1, 0, 1.0),
        (-1, 0, 1.0),
        (1, 1, sq2),
        (1, -1, sq2),
        (-1, 1, sq2),
        (-1, -1, sq2),
    ]

    def hx(r, c):
        dr, dc = abs(r - t[0]), abs(c - t[1])
        return max(dr, dc) + (sq2 - 1) * min(dr, dc)

    g = {s: 0.0}
    heap = [(hx(*s), 0.0, s)]
    closed = set()
    while heap:
        _, gc, (r, c) = heapq.heappop(heap)
        if (r, c) == t:
            return gc
        if (r, c) in closed:
            continue
        closed.add((r, c))
        for dr, dc, cost in moves:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w and free[nr, nc]):
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            ng = gc + cost
            if ng < g.get((nr, nc), math.inf):
                g[(nr, nc)] = ng
                heapq.heappush(heap, (ng + hx(nr, nc), ng, (nr, nc)))
    return math.inf


def p95(xs: list[float]) -> float:
    return float(np.percentile(xs, 95)) if xs else float("nan")


def bench_map(name: str, grid: GridMap, stations: dict[str, tuple[float, float]], pairs: int, peers: int) -> dict:
    t0 = time.perf_counter()
    planner = Planner(grid, robot_radius=0.25, margin=0.1, stations=stations)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    planner.warm()
    warm_s = time.perf_counter() - t0
    rng = np.random.default_rng(42)
    free = np.argwhere(~planner.static_blocked)
    times, cpu, lengths, nps, cross, done, unreachable = [], [], [], [], [], [], 0
    while len(times) < pairs:
        a, b = (planner.map.center_of(*free[i]) for i in rng.integers(len(free), size=2))
        t0, c0 = time.perf_counter(), time.process_time()
        plan = planner.plan(a, b)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        if plan is None:
            unreachable += 1
            continue
        times.append(dt)
        cpu.append(dc)
        lengths.append(plan.d)
        nps.append(plan.np)
        done.append((a, b, plan))
        if math.dist(a, b) >= 0.8 * max(planner.map.size_m):
            cross.append(dt)
    # Bids as the robot makes them: robot somewhere, task from A to B, home to the nearest station.
    model = packaged("default")
    bid_times, bid_cpu, warm_times, warm_cpu = [], [], [], []
    for i in range(pairs):
        pos, other = (planner.map.center_of(*free[j]) for j in rng.integers(len(free), size=2))
        a, b, _ = done[i]
        planner.field_cache = FieldCache(planner._static, keep=32)  # nothing known of this task yet
        for robot, wall_s, cpu_s in ((pos, bid_times, bid_cpu), (other, warm_times, warm_cpu)):
            t0, c0 = time.perf_counter(), time.process_time()
            compute_bid(model, _StaticPlans(planner), position=robot, battery=80.0, speed=0.3, start=a, goal=b)
            wall_s.append(time.perf_counter() - t0)
            cpu_s.append(time.process_time() - c0)
    # Bids with the task's legs announced (as stations send them): the robot reads its leg to each task's start
    # off one distance field from its own position, swept once for all of them (timed apart).
    cid = RobotCID(planner, default_speed=0.3)
    legs = []
    for _a, b, plan in done[:pairs]:
        home = planner.nearest_station(b)
        task, back = PathLeg(d=plan.d, np=plan.np), PathLeg(d=home.plan.d, np=home.plan.np)
        legs.append(TaskLegs(task=task, home=back, station=home.station, inflation_m=planner.inflation,
                             resolution_m=planner.resolution))  # fmt: skip
    robot = planner.map.center_of(*free[rng.integers(len(free))])
    c0 = time.process_time()
    planner.leg_from(robot, done[0][0])
    own_field_cpu = time.process_time() - c0
    leg_cpu = []
    for (a, b, _), lg in zip(done[:pairs], legs, strict=True):
        c0 = time.process_time()
        cid.bid(robot, 80.0, a, b, (), legs=lg)
        leg_cpu.append(time.process_time() - c0)
    # The peer on the first few pairs (it takes about a second each).
    inflated_free = ~planner.static_blocked
    ours, theirs = [], []
    for a, b, _ in done[:peers]:
        s, t = planner.map.cell_of(*a), planner.map.cell_of(*b)
        t0 = time.perf_counter()
        ref = textbook_astar(inflated_free, s, t)
        theirs.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        again = planner.plan(a, b)
        ours.append(time.perf_counter() - t0)
        assert abs(ref * planner.resolution - again.grid_length) < 1e-6, (ref, again.grid_length)
    return {
        "map": name,
        "grid": list(planner.map.shape),
        "planning_resolution_m": planner.resolution,
        "build_s": round(build_s, 3),
        "station_fields_s": round(warm_s, 3),
        "pairs": len(times),
        "unreachable_skipped": unreachable,
        "plan_ms_p50": round(1e3 * float(np.median(times)), 2),
        "plan_ms_p95": round(1e3 * p95(times), 2),
        "plan_ms_max": round(1e3 * max(times), 2),
        "plan_cpu_ms_p95": round(1e3 * p95(cpu), 2),
        "cross_map_pairs": len(cross),
        "cross_map_ms_p95": round(1e3 * p95(cross), 2),
        "mean_d_m": round(float(np.mean(lengths)), 2),
        "mean_np": round(float(np.mean(nps)), 2),
        "bid_ms_p50": round(1e3 * float(np.median(bid_times)), 2),
        "bid_ms_p95": round(1e3 * p95(bid_times), 2),
        "bid_cpu_ms_p95": round(1e3 * p95(bid_cpu), 2),
        "bid_warm_ms_p50": round(1e3 * float(np.median(warm_times)), 2),
        "bid_warm_ms_p95": round(1e3 * p95(warm_times), 2),
        "bid_warm_cpu_ms_p95": round(1e3 * p95(warm_cpu), 2),
        "own_field_cpu_ms": round(1e3 * own_field_cpu, 2),
        "bid_with_legs_cpu_ms_p50": round(1e3 * float(np.median(leg_cpu)), 2),
        "bid_with_legs_cpu_ms_p95": round(1e3 * p95(leg_cpu), 2),
        "peer_textbook_astar_ms_mean": round(1e3 * float(np.mean(theirs)), 1),
        "ours_on_peer_pairs_ms_mean": round(1e3 * float(np.mean(ours)), 2),
        "speedup_vs_textbook": round(float(np.mean(theirs)) / float(np.mean(ours)), 1),
    }


def main() -> None:
    """``plan.py [PAIRS [PEERS]]``; ``--smoke``: 5 pairs, 1 peer."""
    smoke = "--smoke" in sys.argv
    argv = [a for a in sys.argv[1:] if a != "--smoke"] or (["5", "1"] if smoke else [])
    pairs = int(argv[0]) if argv else 200
    peers = int(argv[1]) if len(argv) > 1 else 6
    results = [
        bench_map("test-50m", test_map(), {"s1": (-22.0, -22.0), "s2": (22.0, 0.0), "s3": (-10.0, 22.0)}, pairs, peers)
    ]
    maps = ROOT.parent / "shared" / "maps"  # Nav2's warehouse, beside the checkout
    if not smoke and (maps / "warehouse.yaml").exists():
        wh = load_ros_map(maps / "warehouse.yaml")
        results.append(bench_map("warehouse", wh, {"s1": (-13.0, -23.0), "s2": (12.0, 20.0)}, pairs, peers))
    for r in results:
        print(
            f"{r['map']:10s} grid {r['grid']}  plan p50 {r['plan_ms_p50']} ms  p95 {r['plan_ms_p95']} ms  "
            f"(cpu {r['plan_cpu_ms_p95']}; cross-map p95 {r['cross_map_ms_p95']} ms, n={r['cross_map_pairs']})  "
            f"bid p95 cold {r['bid_ms_p95']} ms (cpu {r['bid_cpu_ms_p95']}) warm {r['bid_warm_ms_p95']} ms "
            f"(cpu {r['bid_warm_cpu_ms_p95']})  with announced legs: cpu p50 {r['bid_with_legs_cpu_ms_p50']} ms "
            f"p95 {r['bid_with_legs_cpu_ms_p95']} ms after one own field ({r['own_field_cpu_ms']} ms)  "
            f"textbook A* {r['peer_textbook_astar_ms_mean']} ms vs ours "
            f"{r['ours_on_peer_pairs_ms_mean']} ms"
        )
    goals = {"plan_ms_p95": 50.0, "bid_ms_p95": 100.0}
    ok = all(r["plan_ms_p95"] <= goals["plan_ms_p95"] and r["bid_ms_p95"] <= goals["bid_ms_p95"] for r in results)
    ok_cpu = all(
        r["plan_cpu_ms_p95"] <= goals["plan_ms_p95"] and r["bid_cpu_ms_p95"] <= goals["bid_ms_p95"] for r in results
    )
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    print(json.dumps({"bench": "plan", "goals": goals, "met": ok, "met_cpu": ok_cpu, "load_avg_1min": load,
                      "cpus": os.cpu_count(), "maps": results}))  # fmt: skip


if __name__ == "__main__":
    main()
