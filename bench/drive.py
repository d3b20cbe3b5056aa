"""The robot's per-step driving cost, without processes or Zenoh: world, scans and drivers in one loop.

``N`` robots on ``paper`` (with its dynamic obstacles) drive to drawn goals, a new one on each arrival,
for ``--steps`` world steps of 0.2 s: each step every robot's ``Driver.step`` (path following, tracking,
avoidance) reads its ``RobotState`` (pose, velocity, 32-ray scan) and its command goes to the world.
Prints the mean CPU milliseconds (thread time, less sensitive to a shared machine's load) per robot step
of the driver (planning apart) and of the world's step and states, and a digest of every command: two
versions of the code that drive identically print the same digest.

Usage: ``python bench/drive.py [--robots 10] [--steps 600] [--seed 1]``. The last line is JSON.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import struct
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot_agent.driver import Driver
from robot_agent.motion import MotionLimits
from robot_agent.planning import Planner
from world_server import states
from world_server.bodies import RobotSpec
from world_server.grid import to_occupancy_grid
from world_server.maps import load_map
from world_server.world import World


def free_point(world: World, rng: np.random.Generator) -> tuple[float, float]:
    x0, y0, x1, y1 = world.map.bounds
    while True:
        x, y = float(rng.uniform(x0 + 1, x1 - 1)), float(rng.uniform(y0 + 1, y1 - 1))
        if world.is_free(x, y, 0.6):
            return x, y


def timed(fn, acc: list[float]):
    def wrapper(*args, **kwargs):
        t0 = time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[0] += time.thread_time() - t0

    return wrapper


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    for name, default in (("robots", 10), ("steps", 600), ("seed", 1)):
        ap.add_argument(f"--{name}", type=int, default=default)
    ap.add_argument("--smoke", action="store_true", help="2 robots, 50 steps: a check that it runs")
    a = ap.parse_args()
    if a.smoke:
        a.robots, a.steps = 2, 50
    world = World(load_map("paper"), seed=a.seed)
    world.dt = 0.2
    rng = np.random.default_rng(a.seed)
    limits = MotionLimits()
    planner = Planner.from_occupancy_grid(to_occupancy_grid(world.map, True), robot_radius=limits.radius,
                                          margin=limits.plan_margin)  # fmt: skip
    plan_s = [0.0]
    for name in ("plan", "estimate"):  # planning is timed apart: a fleet shares its fields, this loop does not
        setattr(planner, name, timed(getattr(planner, name), plan_s))
    drivers = []
    for i in range(a.robots):
        world.add_robot(RobotSpec(f"r{i + 1}", limits.radius, 20.0, limits.max_v, limits.max_w, limits.max_acc),
                        (*free_point(world, rng), 0.0))  # fmt: skip
        drivers.append(Driver(planner, limits))
    digest = hashlib.sha256()
    drive_s = world_s = 0.0
    arrivals = 0
    for _ in range(a.steps):
        t0 = time.thread_time()
        robot_states = [states.robot_state(world, i) for i in range(a.robots)]
        t1 = time.thread_time()
        for i, (driver, st) in enumerate(zip(drivers, robot_states, strict=True)):
            if driver.goal is None:
                driver.go(free_point(world, rng))
            step = driver.step(st.pose, (st.velocity.v, st.velocity.w), st.scan, world.t, world.dt)
            if step.arrived or step.failed:
                arrivals += 1
                driver.stop()
            digest.update(struct.pack("<2d", step.v, step.w))
            world.command(f"r{i + 1}", step.v, step.w)
        t2 = time.thread_time()
        world.step()
        world_s += time.thread_time() - t2 + t1 - t0
        drive_s += t2 - t1
    n = a.steps * a.robots
    out = {"robots": a.robots, "steps": a.steps, "driver_ms_per_robot_step": round((drive_s - plan_s[0]) / n * 1e3, 4),
           "planning_s": round(plan_s[0], 2),
           "world_ms_per_step": round(world_s / a.steps * 1e3, 3), "arrivals": arrivals,
           "collisions": {k: sum(r.collisions[k] for r in world.robots) for k in ("wall", "robot", "obstacle")},
           "digest": digest.hexdigest()[:16]}  # fmt: skip
    line = ("driver {driver_ms_per_robot_step:.3f} ms per robot step (planning apart: {planning_s:.1f} s); world "
            "(step + states) {world_ms_per_step:.2f} ms per step; {arrivals} arrivals; digest {digest}")  # fmt: skip
    print(line.format(**out))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
