"""Cost of the robot's driving step with moving-obstacle avoidance (goal: well under 1 ms on average).

One robot drives (4, 4) -> (20, 4) and back across the hall (tests/robot_agent/maps/hall.toml) in an in-process
world (real pymunk, real scans, ``--obstacles`` wandering people in the zone on the way), with the real
``Driver`` (planner on the world's map, static-map labelling, tracking, velocity-obstacle sampling).
Only ``Driver.step`` is timed (thread CPU time), not the world, and not the steps that (re)planned.
Peer, in the same run on the same drives:
the same step with tracking switched off (every unmapped point static, no movers: the plain DWA sampler).
Collisions are counted too, but without the lockstep lag of the real processes (bench/avoid_sweep.py
measures those end to end).

    python bench/avoid.py [SEEDS=1-4] [OBSTACLES=3] [STEPS=1500]

Last line: JSON.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robot_agent.driver import Driver  # noqa: E402
from robot_agent.motion import MotionLimits, PathFollower, avoid, scan_hits  # noqa: E402
from robot_agent.planning import Planner  # noqa: E402
from world_server import states  # noqa: E402
from world_server.bodies import RobotSpec  # noqa: E402
from world_server.grid import to_occupancy_grid  # noqa: E402
from world_server.maps import load_map  # noqa: E402
from world_server.world import World  # noqa: E402

HALL = ROOT / "tests" / "robot_agent" / "maps" / "hall.toml"


def _static_only(self, pose, velocity, scan, t, dt, wish, on_map=None):
    """The peer: the sampler with every hit static and no movers (the plain DWA of before)."""
    _, points = scan_hits(scan)
    return avoid(wish, velocity, points, self.limits, dt)


def run(seed: int, obstacles: int, steps: int, static_only: bool) -> dict:
    wmap = load_map(HALL)
    world = World(wmap, seed=seed, obstacles=obstacles)
    world.add_robot(RobotSpec("r1"), pose=(4.0, 4.0, 0.0))
    planner = Planner.from_occupancy_grid(to_occupancy_grid(wmap), robot_radius=0.25, margin=0.1)
    driver = Driver(planner, MotionLimits())
    goals = [(20.0, 4.0), (4.0, 4.0)]
    original = PathFollower.avoidance
    if static_only:
        PathFollower.avoidance = _static_only
    costs, arrivals = [], 0
    try:
        driver.go(goals[0])
        for _ in range(steps):
            st = states.robot_state(world, 0)
            follower = driver.follower
            t0 = time.thread_time_ns()
            step = driver.step(st.pose, (st.velocity.v, st.velocity.w), st.scan, world.t, world.dt)
            if driver.follower is follower:  # a step that planned measures the planner, not avoidance
                costs.append(time.thread_time_ns() - t0)
            if step.arrived:
                arrivals += 1
                driver.go(goals[arrivals % 2])
            world.command("r1", step.v, step.w)
            world.step()
    finally:
        PathFollower.avoidance = original
    st = states.robot_state(world, 0)
    ms = np.asarray(costs) / 1e6
    return {"mean_ms": float(ms.mean()), "p95_ms": float(np.percentile(ms, 95)), "max_ms": float(ms.max()),
            "obstacle_collisions": st.collisions.obstacle, "wall_collisions": st.collisions.wall,
            "legs": arrivals}  # fmt: skip


def main() -> None:
    """``avoid.py [SEEDS [OBSTACLES [STEPS]]]``; ``--smoke``: one seed, 200 steps."""
    smoke = "--smoke" in sys.argv
    argv = [a for a in sys.argv[1:] if a != "--smoke"] or (["1", "2", "200"] if smoke else [])
    seeds_arg = argv[0] if argv else "1-4"
    a, _, b = seeds_arg.partition("-")
    seeds = list(range(int(a), int(b or a) + 1))
    obstacles = int(argv[1]) if len(argv) > 1 else 3
    steps = int(argv[2]) if len(argv) > 2 else 1500
    out = {}
    for name, static_only in (("tracking", False), ("static_only_peer", True)):
        runs = [run(s, obstacles, steps, static_only) for s in seeds]
        out[name] = {
            "mean_ms": round(sum(r["mean_ms"] for r in runs) / len(runs), 4),
            "p95_ms": round(max(r["p95_ms"] for r in runs), 4),
            "max_ms": round(max(r["max_ms"] for r in runs), 3),
            "obstacle_collisions": [r["obstacle_collisions"] for r in runs],
            "wall_collisions": sum(r["wall_collisions"] for r in runs),
            "legs": sum(r["legs"] for r in runs),
        }
        o = out[name]
        print(f"{name}: Driver.step mean {o['mean_ms']:.3f} ms, p95 {o['p95_ms']:.3f} ms, max {o['max_ms']:.2f} ms; "
              f"obstacle collisions {o['obstacle_collisions']}, wall {o['wall_collisions']}, legs {o['legs']} "
              f"({len(seeds)} seeds x {steps} steps, {obstacles} obstacles)")  # fmt: skip
    out["cost_ratio_tracking_vs_peer"] = round(out["tracking"]["mean_ms"] / out["static_only_peer"]["mean_ms"], 2)
    print(f"tracking costs {out['cost_ratio_tracking_vs_peer']}x the static-only step")
    print(json.dumps({"seeds": seeds, "obstacles": obstacles, "steps": steps, **out}))


if __name__ == "__main__":
    main()
