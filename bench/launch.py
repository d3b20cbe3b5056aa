"""How long ``btfleet up``, ``ps`` and ``down`` take for N supervised processes, against plain Popen.

Each process is a Python interpreter that prints a ready line and sleeps (what a robot does
before its own work starts). The peer is the same N interpreters started with
``subprocess.Popen`` and waited for on their stdout: the ratio is the supervisor's overhead.

Usage: python bench/launch.py [N ...]      (default 1 10 20). Last line: JSON.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CHILD = "import time; print('ready', flush=True); time.sleep(600)"


def btfleet(*args: str, cwd: Path) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, str(REPO / "cli.py"), *args], cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - t


def plain_popen(n: int) -> float:
    t = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True) for _ in range(n)]
    for p in procs:
        p.stdout.readline()
    took = time.perf_counter() - t
    for p in procs:
        p.kill()
        p.wait()
    return took


def supervised(n: int, work: Path) -> dict[str, float]:
    fleet = work / f"bench{n}.toml"
    fleet.write_text(
        f'name = "bench{n}"\nstop_grace_s = 2\n[process.robot]\ninstances = {n}\n'
        f'command = ["python", "-c", "{CHILD}"]\nready = {{ line = "ready", timeout_s = 60 }}\n'
    )
    run_dir = str(work / "runs" / f"bench{n}")
    up = btfleet("up", str(fleet), cwd=work)
    ps = btfleet("ps", "--run-dir", run_dir, "--no-liveliness", cwd=work)
    down = btfleet("down", "--run-dir", run_dir, cwd=work)
    return {"up_s": up, "ps_s": ps, "down_s": down}


def main(sizes: list[int]) -> dict:
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            peer = plain_popen(n)
            ours = supervised(n, Path(tmp))
            results[n] = {**{k: round(v, 3) for k, v in ours.items()}, "popen_ready_s": round(peer, 3),
                          "up_over_popen": round(ours["up_s"] / peer, 2)}  # fmt: skip
            print(f"N={n}: up {ours['up_s']:.2f} s (plain Popen {peer:.2f} s), ps {ours['ps_s']:.2f} s, "
                  f"down {ours['down_s']:.2f} s", flush=True)  # fmt: skip
    return {"bench": "launch", "cpus": os.cpu_count(), "results": results}


if __name__ == "__main__":  # ``launch.py [N ...]``; ``--smoke``: one process
    _smoke = "--smoke" in sys.argv
    _sizes = [int(a) for a in sys.argv[1:] if a != "--smoke"]
    print(json.dumps(main(_sizes or ([1] if _smoke else [1, 10, 20]))))
