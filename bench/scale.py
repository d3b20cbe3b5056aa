"""Fleet scale and speed: start-up of 20 robots, the lockstep bid burst for 1-100 robots, a fleet to completion.

Every figure comes from a real ``btfleet run`` (router, world, stations, robots as OS processes) and its
``summary.json``:

- start-up: wall seconds from spawning 20 robots to all 20 registered with the world (goal <= 5 s);
- the bid burst (lockstep speed): simulated over wall seconds while running, for 1, 5, 10, 20, 50 (and
  100) robots with 3 tasks each on ``paper`` (2 stations from 20 robots, 5 from 50, 10 from 100; goal >= 5x
  for 50 robots and 150 tasks), capped at ``--sim-s`` simulated seconds each: the robots' CPU seconds are the
  cost of the burst, and its traffic is counted from the summary (deterministic in lockstep, whatever the
  load): rounds per announced task (``task_results[].rounds``), announcements, bids, awards, and the
  auction messages each robot decodes (every announcement and task status, plus its own awards); a world
  that evicted a robot it waited too long for (``evicted`` > 0, the machine overloaded) made the run
  non-deterministic, so its counts are not comparable;
- completion: ``--completion R,S`` (50 robots, 5 stations), one task each, run until every task is completed.

Usage: ``python bench/scale.py [--sizes 1,5,10,20,50,100] [--sim-s 60] [--no-completion] [--completion 100,10]``.
The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def btfleet_run(out: Path, *args: str, timeout: float = 1800) -> tuple[int, dict, float]:
    cmd = [sys.executable, str(REPO / "cli.py"), "run", "--progress", "plain", "--results", str(out), *args]
    t0 = time.monotonic()
    proc = subprocess.run(
        cmd, capture_output=True, text=True, timeout=timeout, env={**os.environ, "PYTHONPATH": str(REPO)}
    )
    wall = time.monotonic() - t0
    path = out / "summary.json"
    if not path.exists():
        raise SystemExit(
            f"btfleet run {' '.join(args)} wrote no summary:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    return proc.returncode, json.loads(path.read_text()), wall


def traffic(s: dict, robots: int, results: Path) -> dict:
    """The auction traffic of one run, from its summary (and the world's log for evictions)."""
    by = s["messages"]["by_topic"]
    rounds = [t["rounds"] for t in s["task_results"] if t["rounds"] > 0]
    heard = sum(by.get(k, 0) for k in ("station.announce", "robot.announce", "station.task_status",
                                       "robot.task_status")) + by.get("station.award", 0) / max(1, robots)  # fmt: skip
    log = results / "logs" / "world.log"
    return {
        "tasks_announced": len(rounds),
        "rounds": sum(rounds),
        "rounds_per_task": round(sum(rounds) / max(1, len(rounds)), 2),
        "announcements": by.get("station.announce", 0),
        "bids": by.get("robot.bid", 0),
        "awards": by.get("station.award", 0),
        "auction_msgs_per_robot": round(heard),
        "evicted": log.read_text(errors="replace").count("evicted") if log.exists() else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1,5,10,20,50")
    ap.add_argument("--sim-s", type=float, default=60.0, help="simulated seconds per speed run")
    ap.add_argument("--no-completion", action="store_true", help="skip the run to completion")
    ap.add_argument("--completion", default="50,5", help="robots,stations of the run to completion (one task each)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--smoke", action="store_true", help="2 robots for 5 simulated seconds, no completion run")
    a = ap.parse_args()
    if a.smoke:
        a.sizes, a.sim_s, a.no_completion = "2", 5.0, True
    out: dict = {"cpus": os.cpu_count(), "load_avg_1m_at_start": round(os.getloadavg()[0], 2)}
    with tempfile.TemporaryDirectory(prefix="btfleet-bench-") as tmp:
        tmp = Path(tmp)
        # 1. Start-up of 20 robots (no tasks: the run ends once they are registered).
        n0 = "2" if a.smoke else "20"
        code, s, wall = btfleet_run(tmp / "startup", "--robots", n0, "--tasks-per-robot", "0", "--seed", str(a.seed))
        reg = s["wall"]["startup"]["robots_registered_s"]
        rss = [v for v in s["robot_peak_rss_mb"].values() if v is not None]
        out["startup_20"] = {"robots_registered_s": reg, "goal_s": 5.0, "met": reg <= 5.0,
                             "robot_peak_rss_mb_max": max(rss, default=None), "run_wall_s": round(wall, 2)}  # fmt: skip
        print(f"20 robots registered in {reg:.2f} s wall (goal <= 5 s); peak RSS per robot up to "
              f"{max(rss, default=0):.1f} MB", flush=True)  # fmt: skip

        # 2. Lockstep speed by fleet size.
        speed = {}
        for n in [int(v) for v in a.sizes.split(",") if v]:
            args = [
                "--robots",
                str(n),
                "--tasks-per-robot",
                "3",
                "--seed",
                str(a.seed),
                "--sim-time-limit",
                f"{a.sim_s:g}",
            ]
            if n >= 20:
                args += ["--stations", "10" if n >= 100 else "5" if n >= 50 else "2"]
            code, s, wall = btfleet_run(tmp / f"speed{n}", *args)
            cpu = s["wall"].get("cpu_s", {})
            robots_cpu = sum(v for k, v in cpu.items() if k.startswith("robot@"))
            speed[n] = {
                **traffic(s, n, tmp / f"speed{n}"),
                "sim_over_wall": s["sim_over_wall"],
                "sim_s": s["sim_time_s"],
                "tasks": s["tasks"]["total"],
                "completed": s["tasks"]["completed"],
                "robot_cpu_s_mean": round(robots_cpu / n, 2),
                "cpu_s": {
                    "robots": round(robots_cpu, 1),
                    "world": cpu.get("world"),
                    "runner": cpu.get("runner"),
                    "stations": round(sum(v for k, v in cpu.items() if k.startswith("station@")), 1),
                    "router": cpu.get("router"),
                },
            }
            print(f"lockstep {n:>2} robots, {s['tasks']['total']:>3} tasks: {s['sim_over_wall']:6.2f}x real time "
                  f"({s['sim_time_s']:.0f} sim s; CPU s robots {robots_cpu:.1f}, world {cpu.get('world')}, "
                  f"runner {cpu.get('runner')})", flush=True)  # fmt: skip
            f = speed[n]
            print(f"  rounds per task {f['rounds_per_task']} ({f['rounds']} for {f['tasks_announced']}); messages: "
                  f"{f['announcements']} announcements, {f['bids']} bids, {f['awards']} awards; "
                  f"{f['auction_msgs_per_robot']} auction messages decoded per robot; evicted {f['evicted']}",
                  flush=True)  # fmt: skip
        out["lockstep_speed"] = speed
        if 10 in speed:
            out["lockstep_10_goal_50x_met"] = speed[10]["sim_over_wall"] >= 50

        # 3. Fifty robots, five stations, to completion.
        if not a.no_completion:
            nr, ns = a.completion.split(",")
            code, s, wall = btfleet_run(tmp / "completion", "--robots", nr, "--stations", ns, "--tasks-per-robot", "1",
                                        "--seed", str(a.seed), "--sim-time-limit", "3600", timeout=7200)  # fmt: skip
            t = s["tasks"]
            rss = max(v or 0 for v in s["robot_peak_rss_mb"].values())
            out["completion"] = {"robots": int(nr), "stations": int(ns), "exit": code, "tasks": t,
                                 "makespan_s": s["makespan_s"], "wall_s": round(wall, 1),
                                 "sim_over_wall": s["sim_over_wall"], "ended": s["ended"],
                                 "collisions": s["collisions"], "help_calls": s["help_calls"],
                                 "robot_peak_rss_mb_max": rss}  # fmt: skip
            print(f"{nr} robots, {ns} stations: {t['completed']}/{t['total']} completed, {t['failed']} failed, "
                  f"{t['lost']} lost; makespan {s['makespan_s']:.0f} sim s in {wall:.0f} s wall ({s['ended']})",
                  flush=True)  # fmt: skip
    print(json.dumps(out))


if __name__ == "__main__":
    main()
