"""World step cost: 50 robots and 20 dynamic obstacles (goal: <= 0.5 ms of world CPU per step).

Measures, in one run, on the built-in ``paper`` map and on Nav2's warehouse map:
- the world step (command ramp, control bodies aimed with pymunk.batch, physics sub-steps, state read-back,
  batteries, docking, obstacle steering), as thread CPU time per step;
- the same step with the control bodies set body by body in Python (the peer the batch path replaces);
- sensing and messages: a 32-ray scan per robot, batched (``sensors.RayCaster``) against pymunk's query per
  ray (the peer), and building + encoding every robot's RobotState.

Usage: python bench/world_step.py [--robots 50] [--obstacles 20] [--steps 2000]. Last line: JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from protocol import encode
from world_server.bodies import RobotSpec
from world_server.maps import load_map
from world_server.world import World


class PerBodyWorld(World):
    """The peer: identical world, but every control body's velocity is set by a Python attribute write."""

    def _aim(self, data, h):
        heading = data[self._rows, 0] + self.drive.w * (0.5 * h)
        vx, vy = self.drive.v * np.cos(heading), self.drive.v * np.sin(heading)
        for i, robot in enumerate(self.robots):
            robot.control.velocity = (float(vx[i]), float(vy[i]))
            robot.control.angular_velocity = float(self.drive.w[i])
        for control, (ox, oy) in zip(self.crowd.controls, self.crowd.velocity.tolist(), strict=True):
            control.velocity = (ox, oy)


def shared_map(name: str) -> Path:
    beside = Path(__file__).resolve().parent.parent.parent / "shared" / "maps" / f"{name}.yaml"
    return beside if beside.exists() else Path(f"/work/shared/maps/{name}.yaml")


def build(cls, wmap, robots: int, obstacles: int) -> World:
    world = cls(wmap, seed=1, obstacles=obstacles)
    for i in range(robots):
        world.add_robot(RobotSpec(f"r{i}"))
    return world


def measure_steps(world: World, steps: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    ids = [r.spec.id for r in world.robots]
    for _ in range(50):
        world.step()
    cpu = np.empty(steps)
    for k in range(steps):
        if k % 20 == 0:  # a new command per robot once a second (at dt = 0.05)
            for rid in ids:
                world.command(rid, float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-1.5, 1.5)))
        t0 = time.thread_time_ns()
        world.step()
        cpu[k] = time.thread_time_ns() - t0
    return cpu / 1e6


def measure_outputs(world: World, rounds: int) -> tuple[float, float, float]:
    """(ms per scan round of every robot: batched, pymunk's query per ray (the peer), ms per round of every
    robot's RobotState build + encode incl. the batched scans). Each round casts afresh (no cached scans)."""
    from world_server import states

    n = len(world.robots)
    t0 = time.thread_time_ns()
    for _ in range(rounds):
        world._scans = None
        for i in range(n):
            world.scan(i)
    scan_ms = (time.thread_time_ns() - t0) / 1e6 / rounds
    t0 = time.thread_time_ns()
    for _ in range(rounds):
        for i in range(n):
            x, y, th = world.pose[i]
            world.scanner.scan(world.space, float(x), float(y), float(th), world.robots[i].query_filter)
    peer_ms = (time.thread_time_ns() - t0) / 1e6 / rounds
    t0 = time.thread_time_ns()
    for _ in range(rounds):
        world._scans = None
        for i in range(n):
            encode(states.robot_state(world, i))
    return scan_ms, peer_ms, (time.thread_time_ns() - t0) / 1e6 / rounds


def stats(ms: np.ndarray) -> dict[str, float]:
    return {
        "mean_ms": round(float(ms.mean()), 4),
        "p50_ms": round(float(np.median(ms)), 4),
        "p99_ms": round(float(np.percentile(ms, 99)), 4),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=50)
    ap.add_argument("--obstacles", type=int, default=20)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--smoke", action="store_true", help="5 robots, 2 obstacles, 50 steps: a check that it runs")
    args = ap.parse_args()
    if args.smoke:
        args.robots, args.obstacles, args.steps = 5, 2, 50
    result: dict[str, object] = {"robots": args.robots, "obstacles": args.obstacles, "steps": args.steps}
    for name, spec in (("paper", "paper"), ("warehouse", shared_map("warehouse"))):
        wmap = load_map(spec)
        batch = build(World, wmap, args.robots, args.obstacles)
        peer = build(PerBodyWorld, wmap, args.robots, args.obstacles)
        b, p = stats(measure_steps(batch, args.steps)), stats(measure_steps(peer, args.steps))
        scan_ms, scan_peer_ms, state_ms = measure_outputs(batch, 20)
        row = {
            "static_shapes": len(batch.static_shapes),
            "step": b,
            "step_per_body_peer": p,
            "peer_over_batch": round(p["mean_ms"] / b["mean_ms"], 2),
            "scan_all_robots_ms": round(scan_ms, 3),
            "scan_pymunk_peer_ms": round(scan_peer_ms, 3),
            "scan_peer_over_batch": round(scan_peer_ms / scan_ms, 2),
            "states_all_robots_ms": round(state_ms, 3),
            "goal_met": b["mean_ms"] <= 0.5,
        }
        result[name] = row
        print(
            f"{name}: step mean {b['mean_ms']:.3f} ms (p50 {b['p50_ms']:.3f}, p99 {b['p99_ms']:.3f}); "
            f"per-body peer {p['mean_ms']:.3f} ms ({row['peer_over_batch']}x); "
            f"scans {scan_ms:.2f} ms batched vs {scan_peer_ms:.2f} ms by pymunk queries "
            f"({row['scan_peer_over_batch']}x), states+encode {state_ms:.2f} ms per round of {args.robots} robots; "
            f"{row['static_shapes']} static shapes"
        )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
