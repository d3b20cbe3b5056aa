"""Per-step cost of a lockstep fleet: CPU seconds per simulated second for each role, and the steady speed.

Each size runs twice with the same random seed (``btfleet run --sim-time-limit`` short, then long); the difference
of the two runs' CPU seconds per process, over the difference of their simulated seconds, is the cost of a
simulated second once everything has started and the first auctions are over (start-up, the map and the
planner's warm-up cancel out). The steady speed is the difference of simulated over the difference of wall
seconds. CPU seconds are less sensitive to the load of a shared machine than wall seconds. One robot's CPU per
step is the robots' CPU difference over the robots and the steps between the two runs (0.2 s steps).

Usage: ``python bench/step.py [--sizes 1,3,10] [--short 20] [--long 80] [--seed 1] [--tasks-per-robot 3]``.
The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ROLES = ("robots", "world", "stations", "router", "runner")
#: The world's step (simulated seconds): ``btfleet run``'s default scenario.
DT = 0.2


def run(out: Path, robots: int, limit: float, seed: int, tasks: int) -> dict:
    cmd = [sys.executable, str(REPO / "cli.py"), "run", "--progress", "plain", "--results", str(out),
           "--robots", str(robots), "--tasks-per-robot", str(tasks), "--seed", str(seed), "--lockstep",
           "--sim-time-limit", f"{limit:g}"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    path = out / "summary.json"
    if not path.exists():
        raise SystemExit(f"btfleet run wrote no summary:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return json.loads(path.read_text())


def by_role(summary: dict) -> dict[str, float]:
    cpu = summary["wall"]["cpu_s"]
    out = dict.fromkeys(ROLES, 0.0)
    for name, v in cpu.items():
        role = name.split("@")[0]
        out[{"robot": "robots", "station": "stations"}.get(role, role)] += v or 0.0
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1,3,10")
    ap.add_argument("--short", type=float, default=20.0, help="simulated seconds of the short run")
    ap.add_argument("--long", type=float, default=80.0, help="simulated seconds of the long run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tasks-per-robot", type=int, default=3)
    ap.add_argument("--smoke", action="store_true", help="1 robot, 4 and 8 simulated seconds: a check that it runs")
    a = ap.parse_args()
    if a.smoke:
        a.sizes, a.short, a.long, a.tasks_per_robot = "1", 4.0, 8.0, 1
    out: dict = {"load_avg_1m_at_start": round(os.getloadavg()[0], 2), "sizes": {}}
    with tempfile.TemporaryDirectory(prefix="btfleet-step-") as tmp:
        for n in [int(v) for v in a.sizes.split(",") if v]:
            s0 = run(Path(tmp) / f"{n}-short", n, a.short, a.seed, a.tasks_per_robot)
            s1 = run(Path(tmp) / f"{n}-long", n, a.long, a.seed, a.tasks_per_robot)
            sim = s1["sim_time_s"] - s0["sim_time_s"]
            c0, c1 = by_role(s0), by_role(s1)
            per = {r: round((c1[r] - c0[r]) / sim, 4) for r in ROLES}
            per["total"] = round(sum(per.values()), 4)
            # One robot's CPU per world step (the scenario's dt, 0.2 s): the figure the step goals are about.
            robot_step_ms = 1e3 * (c1["robots"] - c0["robots"]) / n / (sim / DT)
            # Wall seconds of the run itself (last registration to stop), which leave start-up out.
            rw0, rw1 = (s["sim_time_s"] / s["sim_over_wall"] for s in (s0, s1))
            steady = sim / (rw1 - rw0) if rw1 > rw0 else 0.0
            out["sizes"][n] = {"cpu_s_per_sim_s": per, "robot_cpu_ms_per_step": round(robot_step_ms, 3),
                               "steady_sim_over_wall": round(steady, 2), "sim_over_wall_long": s1["sim_over_wall"],
                               "sim_s": sim}  # fmt: skip
            costs = ", ".join(f"{r} {v:.3f}" for r, v in per.items())
            print(f"{n:>2} robots: CPU s per simulated s {costs}; one robot {robot_step_ms:.2f} ms CPU per step; "
                  f"steady {steady:.1f}x real time "
                  f"(whole long run {s1['sim_over_wall']:.1f}x)", flush=True)  # fmt: skip
    out["load_avg_1m_at_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
