"""Memory of one robot process before its first retraining (goal: at most 60 MB RSS).

Starts a Zenoh router (in this process), a lockstep ``btfleet world`` on ``paper`` and one
``btfleet robot``; a scripted station announces tasks so the robot plans and bids (three chained
CID evaluations per announcement), awards one, and the robot drives it. After ``--steps`` world
steps the robot's VmRSS and VmHWM (the goal's figure: peak RSS) are read from /proc, and whether torch
is mapped into it; PSS and USS (private pages only) from /proc/PID/smaps_rollup say how much of the RSS
is shared with other processes (libraries, the shared distance-field files). As ``btfleet run`` does,
the robot gets a field-cache directory (``--no-field-cache``: it keeps its fields in its own memory).
Peers measured in the same run: the world process, and a bare ``python -c "import torch"``.

    python bench/robot_rss.py [--steps 600] [--map paper] [--no-field-cache]

Last line: JSON.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from protocol.transport import TransportSettings, open_session  # noqa: E402
from tests.conftest import btfleet_cmd, free_port  # noqa: E402
from tests.robot_agent.helpers import ScriptedStation  # noqa: E402


def top_mappings(pid: int, n: int = 8) -> list[tuple[str, float]]:
    """The largest resident mappings (heap, anonymous, libraries, shared memory), MB."""
    rss: dict[str, int] = {}
    name = "[anon]"
    for line in Path(f"/proc/{pid}/smaps").read_text().splitlines():
        parts = line.split()
        if parts and not parts[0].endswith(":"):
            name = parts[5] if len(parts) > 5 else "[anon]"
        elif parts and parts[0] == "Rss:":
            rss[name] = rss.get(name, 0) + int(parts[1])
    return [(k, round(v / 1024, 1)) for k, v in sorted(rss.items(), key=lambda kv: -kv[1])[:n]]


def robot_cmd(*args: str) -> list[str]:
    """The robot's command line as ``btfleet run`` starts it (``python -m robot_agent``, or ``btfleet robot``)."""
    if os.environ.get("BTFLEET_RSS_FULL_CLI"):
        return btfleet_cmd("robot", *args)
    return [sys.executable, "-m", "robot_agent", *args]


def mem(pid: int) -> dict:
    status = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)
    rollup = {}
    for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines()[1:]:
        key, value = line.split(":", 1)
        rollup[key] = int(value.split()[0])
    maps = Path(f"/proc/{pid}/maps").read_text()
    return {
        "rss_mb": round(int(status["VmRSS"].split()[0]) / 1024, 1),
        "peak_mb": round(int(status["VmHWM"].split()[0]) / 1024, 1),
        "pss_mb": round(rollup["Pss"] / 1024, 1),
        "uss_mb": round((rollup["Private_Clean"] + rollup["Private_Dirty"]) / 1024, 1),
        "threads": int(status["Threads"]),
        "torch_mapped": "libtorch" in maps,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--map", default="paper")
    ap.add_argument(
        "--robot-log", help="write the robot's log here (with BTFLEET_LOG_LEVEL=DEBUG: RSS per start-up stage)"
    )
    ap.add_argument("--no-field-cache", action="store_true", help="no shared field directory (fields in memory)")
    ap.add_argument("--smoke", action="store_true", help="60 steps: a check that it runs")
    args = ap.parse_args()
    if args.smoke:
        args.steps = 60
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(TransportSettings(mode="router", listen=[endpoint]))
    fleet = "bench-rss"
    procs = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            world = subprocess.Popen(
                btfleet_cmd("world", "--fleet", fleet, "--connect", endpoint, "--map", args.map, "--lockstep",
                            "--obstacles", "0"),
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=ROOT,
            )  # fmt: skip
            procs.append(world)
            world.stdout.readline()
            t0 = time.monotonic()
            log_to = open(args.robot_log, "w") if args.robot_log else subprocess.DEVNULL  # noqa: SIM115
            fields = [] if args.no_field_cache else ["--field-cache", f"{tmp}/fields"]
            robot = subprocess.Popen(
                robot_cmd("--fleet", fleet, "--connect", endpoint, "--id", "r1", "--cid-db",
                            f"{tmp}/r1.db", "--spawn", "10,10,0", *fields),
                stdout=subprocess.PIPE, stderr=log_to,
                text=True, cwd=ROOT,
            )  # fmt: skip
            procs.append(robot)
            robot.stdout.readline()
            ready_s = time.monotonic() - t0
            s = ScriptedStation(endpoint, fleet)
            tasks = [s.task((10.0 + i, 10.0), (30.0, 12.0 + i)) for i in range(5)]
            for task in tasks:
                s.wait_bid(s.announce(task), "r1")
            s.award(tasks[0], "r1")
            s.wait(lambda: s.clock is not None and s.clock.step >= args.steps, 120, f"{args.steps} steps")
            robot_mem, world_mem = mem(robot.pid), mem(world.pid)
            robot_top = top_mappings(robot.pid)
            s.close()
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                p.wait(10)
            router.close()
    torch_proc = subprocess.run(
        [sys.executable, "-c", "import torch, pathlib; s = pathlib.Path('/proc/self/status').read_text(); "
         "print([l for l in s.splitlines() if l.startswith('VmRSS')][0].split()[1])"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    torch_mb = round(int(torch_proc.stdout.strip()) / 1024, 1)
    print(f"robot  rss {robot_mem['rss_mb']:6.1f} MB  peak {robot_mem['peak_mb']:6.1f} MB  pss "
          f"{robot_mem['pss_mb']:6.1f} MB  uss {robot_mem['uss_mb']:6.1f} MB  threads {robot_mem['threads']}  "
          f"torch mapped: {robot_mem['torch_mapped']}  (ready {ready_s:.2f} s wall after start)")  # fmt: skip
    print("robot's largest mappings (MB): " + ", ".join(f"{Path(k).name} {v}" for k, v in robot_top))
    print(f"world  rss {world_mem['rss_mb']:6.1f} MB  peak {world_mem['peak_mb']:6.1f} MB")
    print(f"python -c 'import torch'  rss {torch_mb:6.1f} MB")
    summary = {
        "bench": "robot_rss",
        "map": args.map,
        "steps": args.steps,
        "field_cache": not args.no_field_cache,
        "goal_mb": 60.0,
        "robot": robot_mem,
        "robot_ready_s": round(ready_s, 2),
        "world": world_mem,
        "import_torch_rss_mb": torch_mb,
        "met": robot_mem["peak_mb"] <= 60.0 and not robot_mem["torch_mapped"],
        "load_avg_1min": os.getloadavg()[0],
        "robot_over_world_peak": round(robot_mem["peak_mb"] / world_mem["peak_mb"], 2),
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
