"""End-to-end avoidance sweep: obstacle collisions of one real robot driving 16 m across the hall.

For each seed and obstacle count it starts a real lockstep world (``tests/robot_agent/maps/hall.toml``, the
wandering obstacles in the 3 m x 6 m zone on the way), a real ``btfleet robot`` process and a scripted
station, awards the robot the drive (4, 4) -> (20, 4) (as
``tests/robot_agent/test_agent_drive.py::test_avoids_dynamic_obstacles_crossing_its_way``), and records the
robot's obstacle and wall collision counts, the closest gap to an obstacle and the simulated time taken.
It runs the code of the checkout it lives in, so a copy of another commit measures that commit.

    python bench/avoid_sweep.py [SEEDS=1-8] [COUNTS=2,3]

Last line: JSON.
"""

from __future__ import annotations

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
from tests.conftest import free_port, stop_all  # noqa: E402
from tests.robot_agent.helpers import ScriptedStation, closest_obstacle_gap  # noqa: E402
from tests.world_server.client import WorldClient  # noqa: E402

HALL = ROOT / "tests" / "robot_agent" / "maps" / "hall.toml"


def _start(cmd: list[str], log: Path, ready: str, timeout: float = 60.0) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    out = log.open("w")
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if ready in log.read_text():
            return proc
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    proc.kill()
    raise RuntimeError(f"{cmd[2]} never printed {ready!r}: {log.read_text()[-2000:]}")


def run_one(seed: int, count: int, tmp: Path) -> dict:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(TransportSettings(mode="router", listen=[endpoint]))
    fleet = f"sweep-{os.getpid()}-{seed}-{count}"
    cli = [sys.executable, str(ROOT / "cli.py")]
    procs: list[subprocess.Popen] = []
    s = observer = None
    try:
        procs.append(_start([*cli, "world", "--fleet", fleet, "--connect", endpoint, "--map", str(HALL),
                             "--lockstep", "--dt", "0.1", "--obstacles", str(count), "--seed", str(seed)],
                            tmp / f"world-{seed}-{count}.log", "world ready"))  # fmt: skip
        s = ScriptedStation(endpoint, fleet, "s1")
        observer = WorldClient(endpoint, fleet, "observer", alive=False)
        procs.append(_start([*cli, "robot", "--fleet", fleet, "--connect", endpoint, "--id", "r1", "--cid-db",
                             str(tmp / f"r1-{seed}-{count}.db"), "--spawn", "4,4,0"],
                            tmp / f"robot-{seed}-{count}.log", "robot r1 ready"))  # fmt: skip
        task = s.task((4.0, 4.0), (20.0, 4.0))
        s.assign(task, "r1")
        closest, finished = closest_obstacle_gap(s, observer, task.header.id, "r1", limit_s=200)
        observer.poll(0.2)
        state = observer.others["r1"]
        return {"seed": seed, "obstacles": count, "obstacle_collisions": state.collisions.obstacle,
                "wall_collisions": state.collisions.wall, "closest_gap_m": round(closest, 3),
                "sim_s": round(s.now, 1), "finished": finished}  # fmt: skip
    finally:
        for closer in (s, observer):
            if closer is not None:
                closer.close()
        stop_all(procs)
        router.close()


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in text.split(",")]


def main() -> None:
    """``avoid_sweep.py [SEEDS [COUNTS]]``; ``--smoke``: one seed with two obstacles."""
    smoke = "--smoke" in sys.argv
    argv = [a for a in sys.argv[1:] if a != "--smoke"] or (["1", "2"] if smoke else [])
    seeds = _seeds(argv[0] if argv else "1-8")
    counts = [int(x) for x in (argv[1] if len(argv) > 1 else "2,3").split(",")]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for count in counts:
            for seed in seeds:
                r = run_one(seed, count, Path(tmp))
                runs.append(r)
                print(f"seed {seed} obstacles {count}: {r['obstacle_collisions']} obstacle collisions, "
                      f"{r['wall_collisions']} wall, closest gap {r['closest_gap_m']:.2f} m, {r['sim_s']} s sim"
                      + ("" if r["finished"] else " (did not finish)"), flush=True)  # fmt: skip
    total = {c: sum(r["obstacle_collisions"] for r in runs if r["obstacles"] == c) for c in counts}
    print(json.dumps({"runs": runs, "obstacle_collisions_by_count": total,
                      "wall_collisions": sum(r["wall_collisions"] for r in runs),
                      "unfinished": sum(not r["finished"] for r in runs)}))  # fmt: skip


if __name__ == "__main__":
    main()
