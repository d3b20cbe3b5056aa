"""Crowds: contacts, time to the goal and help calls of fixed scenarios, each a real lockstep ``btfleet run``.

Scenarios (``--scenarios``, comma-separated):

- ``fifty``: 50 robots, 5 stations, one task each, on ``paper`` (35 of them start packed round station s1);
- ``ten``: 10 robots, 2 stations, 3 tasks each (30), on ``paper`` (``btfleet run --robots 10 --tasks-per-robot 3``);
- ``doorway``: 20 robots start in the left room of a 24 m x 12 m hall and have a task each through the one
  1.2 m doorway into the right room;
- ``corridor``: 10 robots, 5 at each end of a 16 m corridor 2 m wide, swap sides;
- ``warehouse``: 10 robots, 2 stations, one task each, on Nav2's warehouse map (``../shared/maps``; left out
  when it is not there).

For each it prints the contacts (robot-robot, wall, obstacle while the robot drove, obstacle while it stood),
the tasks completed, the mean and the last time to the goal (task completion; the last is the makespan) and
the help calls. ``--peer REV`` runs every scenario a second time from the tree of git revision REV
(``git archive``), in the same call on the same machine, and prints each figure against it; the ratio is
this tree's makespan over the peer's. ``--smoke``: the corridor with 2 robots for 60 simulated seconds (a
check that it runs, seconds). Usage:

    python bench/crowd.py [--scenarios fifty,ten,doorway,corridor,warehouse] [--seeds 1] [--peer REV] [--keep DIR]
        [--smoke]

The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
WAREHOUSE = REPO.parent / "shared" / "maps" / "warehouse.yaml"
KINDS = ("robot", "wall", "obstacle_moving", "obstacle_stopped")

HALL = """name = "doorway-hall"
bounds = [0.0, 0.0, 24.0, 12.0]
resolution = 0.1
obstacles = [{ rect = [11.9, 0.0, 12.1, 5.4] }, { rect = [11.9, 6.6, 12.1, 12.0] }]
stations = [{ id = "s1", pose = [1.0, 10.0, 0.0], docks = 3 }, { id = "s2", pose = [23.0, 2.0, 3.14159], docks = 3 }]
"""

CORRIDOR = """name = "corridor"
bounds = [0.0, 0.0, 24.0, 8.0]
resolution = 0.1
obstacles = [{ rect = [4.0, 0.0, 20.0, 3.0] }, { rect = [4.0, 5.0, 20.0, 8.0] }]
stations = [{ id = "s1", pose = [2.0, 7.2, -1.5708], docks = 3 }, { id = "s2", pose = [22.0, 0.8, 1.5708], docks = 3 }]
"""


def _doorway(n: int = 20) -> tuple[str, str]:
    """``n`` robots in the left room (5 to a row), each with a task to a point in the right room."""
    starts = [(4.0 + 1.5 * (i % 5), 2.5 + 1.6 * (i // 5)) for i in range(n)]
    robots = "".join(f'[[robot]]\nid = "r{i + 1}"\nstart = [{x:g}, {y:g}, 0]\n' for i, (x, y) in enumerate(starts))
    tasks = "".join(f"[[task]]\nstart = [{x:g}, {y:g}]\ngoal = [{x + 11:g}, {12 - y:g}]\n" for x, y in starts)
    return HALL, f'map = "map.toml"\nstations = 2\n{robots}{tasks}'


def _corridor(n: int = 10) -> tuple[str, str]:
    """``n`` robots, half at each end of the corridor, each with a task to the mirrored point at the other end."""
    half = n // 2
    left = [(1.0 + 0.9 * (i % 3), 3.3 + 0.7 * (i // 3)) for i in range(half)]
    right = [(24 - x, 8 - y) for x, y in left][: n - half]
    robots, tasks = "", ""
    for i, (x, y) in enumerate(left + right):
        theta = 0 if i < half else 3.14159
        robots += f'[[robot]]\nid = "r{i + 1}"\nstart = [{x:g}, {y:g}, {theta}]\n'
        tasks += f"[[task]]\nstart = [{x:g}, {y:g}]\ngoal = [{24 - x:g}, {8 - y:g}]\n"
    return CORRIDOR, f'map = "map.toml"\nstations = 2\n{robots}{tasks}'


def scenario(name: str, seed: int, smoke: bool) -> tuple[str | None, str]:
    """(map TOML or None, scenario TOML) of a named scenario."""
    if name == "fifty":
        return None, f'map = "paper"\nseed = {seed}\nrobots = 50\nstations = 5\ntasks_per_robot = 1\n'
    if name == "ten":
        return None, f'map = "paper"\nseed = {seed}\nrobots = 10\nstations = 2\ntasks_per_robot = 3\n'
    if name == "doorway":
        m, s = _doorway()
    elif name == "corridor":
        m, s = _corridor(2 if smoke else 10)
    elif name == "warehouse":
        return None, f'map = "{WAREHOUSE}"\nseed = {seed}\nrobots = 10\nstations = 2\ntasks_per_robot = 1\n'
    else:
        raise SystemExit(f"crowd.py: unknown scenario {name!r} (fifty, ten, doorway, corridor, warehouse)")
    return m, f"seed = {seed}\n{s}"


def run(tree: Path, name: str, seed: int, smoke: bool, work: Path) -> dict:
    where = work / f"{tree.name}-{name}-{seed}"
    where.mkdir(parents=True)
    map_toml, sc = scenario(name, seed, smoke)
    if map_toml:
        (where / "map.toml").write_text(map_toml)
    (where / "scenario.toml").write_text(sc)
    cmd = [sys.executable, str(tree / "cli.py"), "run", str(where / "scenario.toml"), "--progress", "plain",
           "--results", str(where / "results")]  # fmt: skip
    if smoke:
        cmd += ["--sim-time-limit", "60"]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tree)
    path = where / "results" / "summary.json"
    if not path.exists():
        raise SystemExit(f"crowd.py: {name} wrote no summary:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    return figures(json.loads(path.read_text()))


def figures(s: dict) -> dict:
    c = s["collisions"]
    done = [t["completed_t"] for t in s["task_results"] if t["state"] == "completed" and t["completed_t"]]
    out = {k: int(c.get(k, 0)) for k in KINDS}
    if "obstacle_moving" not in c:  # a tree from before the split counts obstacle contacts together
        out["obstacle_moving"], out["obstacle_stopped"] = int(c.get("obstacle", 0)), None
    out.update(tasks=len(s["task_results"]), completed=len(done), help_calls=int(s.get("help_calls", 0)),
               mean_goal_s=round(sum(done) / len(done), 1) if done else None, makespan_s=s.get("makespan_s"),
               sim_over_wall=s.get("sim_over_wall"))  # fmt: skip
    return out


def export(rev: str, work: Path) -> Path:
    tree = work / f"peer-{rev[:10]}"
    tree.mkdir()
    data = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True, check=False)
    if data.returncode:
        raise SystemExit(f"crowd.py: --peer {rev}: {data.stderr.decode().strip()}")
    archive = work / "peer.tar"
    archive.write_bytes(data.stdout)
    with tarfile.open(archive) as tar:
        tar.extractall(tree, filter="data")
    return tree


def _line(name: str, seed: int, f: dict, peer: dict | None) -> str:
    def fmt(k):
        v = f[k]
        return f"{v}" if peer is None else f"{v} (peer {peer[k]})"

    ratio = ""
    if peer and f["makespan_s"] and peer["makespan_s"]:
        ratio = f", makespan {f['makespan_s'] / peer['makespan_s']:.2f}x the peer's"
    return (f"{name} seed {seed}: contacts robot {fmt('robot')}, wall {fmt('wall')}, obstacle while driving "
            f"{fmt('obstacle_moving')}, while standing {fmt('obstacle_stopped')}; completed {fmt('completed')}/"
            f"{f['tasks']}; time to goal mean {fmt('mean_goal_s')} s, last {fmt('makespan_s')} s; help calls "
            f"{fmt('help_calls')}{ratio}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenarios", default="fifty,doorway,corridor,warehouse")
    ap.add_argument("--seeds", default="1", help="comma-separated random seeds")
    ap.add_argument("--peer", default=None, help="git revision to run the same scenarios from, for comparison")
    ap.add_argument("--smoke", action="store_true", help="the corridor, 2 robots, 60 simulated seconds")
    ap.add_argument("--keep", default=None, help="keep every run's results (logs, events) under this directory")
    args = ap.parse_args()
    names = ["corridor"] if args.smoke else [n for n in args.scenarios.split(",") if n]
    if "warehouse" in names and not WAREHOUSE.exists():
        print(f"warehouse left out: {WAREHOUSE} is not there")
        names.remove("warehouse")
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        raise SystemExit(f"crowd.py: --seeds {args.seeds!r}: comma-separated integers") from None
    results = []
    with tempfile.TemporaryDirectory(prefix="crowd-") as tmp:
        work = Path(args.keep) if args.keep else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        peer_tree = export(args.peer, work) if args.peer else None
        for name in names:
            for seed in seeds:
                mine = run(REPO, name, seed, args.smoke, work)
                peer = run(peer_tree, name, seed, args.smoke, work) if peer_tree else None
                print(_line(name, seed, mine, peer), flush=True)
                results.append({"scenario": name, "seed": seed, "this": mine, "peer": peer})
    print(json.dumps({"peer": args.peer, "results": results}))


if __name__ == "__main__":
    main()
