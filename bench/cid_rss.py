"""Memory of a robot process before its first retraining: robot-side CID + planner, without torch.

Each configuration runs in a fresh subprocess that imports the modules, loads the packaged
weights, opens a CID database, builds a planner on a 50 m x 50 m 0.1 m map, runs 200
evaluations and 20 full bids, then prints its RSS (VmRSS) and peak (VmHWM) from /proc, and its RSS after glibc's
malloc_trim (how much of it is freed planner scratch the heap kept). The peer
is the same process that also imports torch, as a ratio measured in this run.

    python bench/cid_rss.py

Last line: JSON.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {root!r})
{extra}
import numpy as np
from robot_agent.cid.inference import ModelSlot, packaged
from robot_agent.cid.store import CIDStore, Row
from robot_agent.cid.trainer import Trainer, load_model
from robot_agent.cid.bidding import compute_bid, can_reach
from robot_agent.planning import GridMap, Planner
import_s = time.perf_counter() - t0
store = CIDStore({db!r})
slot = ModelSlot(load_model(store, "default"))
trainer = Trainer(slot, store)
g = np.zeros((500, 500), dtype=bool)
g[100:103, 20:480] = True
g[300:303, 20:480] = True
planner = Planner(GridMap(g, 0.1, -25, -25), stations={{"s1": (-20.0, -20.0), "s2": (20.0, 20.0)}})
rng = np.random.default_rng(0)
for i in range(200):
    slot.model.predict(float(rng.uniform(1, 60)), 3, 70.0, 0.3)
for i in range(20):
    a, b, c = (tuple(rng.uniform(-24, 24, 2)) for _ in range(3))
    compute_bid(slot.model, planner, position=a, battery=80.0, speed=0.3, start=b, goal=c)
    store.add(Row(xI=a[0], yI=a[1], xF=b[0], yF=b[1], np=2, d=10.0, B=80, V=0.3, dT=1.0, dB=5.0))
status = dict(l.split(":", 1) for l in open("/proc/self/status") if l.startswith(("VmRSS", "VmHWM")))
kb = lambda k: int(status[k].split()[0])
import ctypes
ctypes.CDLL("libc.so.6").malloc_trim(0)  # what the heap could give back: freed query scratch
trimmed = int(dict(l.split(":", 1) for l in open("/proc/self/status") if l.startswith("VmRSS"))["VmRSS"].split()[0])
print({{"rss_mb": round(kb("VmRSS") / 1024, 1), "peak_mb": round(kb("VmHWM") / 1024, 1),
       "rss_after_trim_mb": round(trimmed / 1024, 1),
       "import_s": round(import_s, 3), "torch_loaded": "torch" in sys.modules}})
"""

CONFIGS = {
    "robot_cid_planner": "",
    "robot_cid_planner_zenoh": "import protocol.transport, zenoh",
    "with_torch": "import torch",
    "python_numpy_only": None,
}


def run(name: str, extra: str | None, db: str) -> dict:
    if extra is None:
        code = (
            "import numpy, sys; s = dict(l.split(':', 1) for l in open('/proc/self/status') "
            "if l.startswith(('VmRSS', 'VmHWM'))); "
            "print({'rss_mb': round(int(s['VmRSS'].split()[0]) / 1024, 1), "
            "'peak_mb': round(int(s['VmHWM'].split()[0]) / 1024, 1), 'rss_after_trim_mb': None, "
            "'import_s': 0.0, 'torch_loaded': False})"
        )
    else:
        code = CHILD.format(root=str(ROOT), extra=extra, db=db)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    result = eval(out.stdout.strip().splitlines()[-1])  # our own child's dict literal
    return {"config": name, **result}


def main() -> None:
    """Every configuration in its own child process; ``--smoke`` runs the same (a few seconds in all)."""
    with tempfile.TemporaryDirectory() as tmp:
        results = [run(name, extra, f"{tmp}/{name}.db") for name, extra in CONFIGS.items()]
    for r in results:
        print(
            f"{r['config']:26s} rss {r['rss_mb']:7.1f} MB  peak {r['peak_mb']:7.1f} MB  "
            f"after malloc_trim {r['rss_after_trim_mb']} MB  imports {r['import_s']} s"
        )
    by = {r["config"]: r for r in results}
    goal = 60.0
    summary = {
        "bench": "cid_rss",
        "goal_mb": goal,
        "met": by["robot_cid_planner_zenoh"]["peak_mb"] <= goal,
        "torch_over_robot_peak_ratio": round(by["with_torch"]["peak_mb"] / by["robot_cid_planner"]["peak_mb"], 2),
        "results": results,
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
