"""How much fleet traffic the dashboard's state absorbs, and what one pushed frame costs.

Folds RobotState messages of N robots (as the world sends them, decoded) into a FleetState and times
``apply``; then times building the JSON of the sections a browser frame carries (world, robots, bt,
paths, blackboard) for N robots with a 16-node tree, an 8-point path and a 12-entry blackboard each (all
changed in every frame: the worst case). Last, the robot's side: one ``BlackboardMonitor.message`` on
the shipped tree with the agent's entries. Prints a table, then one JSON line.
Run: /work/main/.venv/bin/python bench/dashboard.py
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fleet.dashboard.state import FleetState
from protocol import keys
from protocol.codec import decode, encode
from protocol.keys import Keys
from protocol.messages import BtBlackboard, BtStatus, NodeStatus, PlannedPath, Point, Pose, RobotState
from protocol.transport import Envelope


def envelopes(n_robots: int, steps: int) -> list[Envelope]:
    k = Keys("bench")
    out = []
    for step in range(steps):
        for r in range(n_robots):
            rid = f"r{r}"
            msg = RobotState(
                robot=rid, pose=Pose(x=r * 0.5, y=step * 0.01, theta=0.1), battery_pct=80, stamp=step * 0.05
            )
            key = k.key(keys.ROBOT_STATE, "main", rid, "world")
            out.append(Envelope(key, k.parse(key), decode(encode(msg), RobotState, key)))
    return out


FRAME = ("world", "robots", "bt", "paths", "blackboard")
#: What a robot's blackboard holds while it drives a task (robot_agent.publishing.Publisher.write_blackboard).
BOARD = {"pose": [12.34, 5.67, -1.57], "battery": 87.5, "docked": False, "task": "s1-0007", "subtask": "2/2 GoTo",
         "carrying": None, "goal": [20.0, 4.0], "help": None, "CanContinue.FB": 71.2, "CanReturn.FB": 80.1,
         "lag": 0.0, "note": "x" * 40}  # fmt: skip


def monitor_us(reps: int = 2000) -> float:
    """Microseconds per BlackboardMonitor.message on the shipped tree, an entry changed each time."""
    from robot_agent import trees
    from robot_agent.bt import ManualClock
    from robot_agent.bt.builder import load_tree, stub_leaves
    from robot_agent.bt.observers import BlackboardMonitor

    clock = ManualClock()
    tree = load_tree(trees.path("robot"), leaf_factory=stub_leaves, clock=clock)
    for key, value in BOARD.items():
        tree.blackboard[key] = value
    mon = BlackboardMonitor("r1", period_s=0.0)
    t0 = time.perf_counter()
    for i in range(reps):
        tree.blackboard["pose"] = [i * 0.01, 5.67, -1.57]
        clock.advance(0.5)
        mon.message(tree)
    return (time.perf_counter() - t0) / reps * 1e6


def frame_cost(state: FleetState, sections: tuple[str, ...], reps: int = 200) -> tuple[float, int]:
    """Milliseconds to build the JSON of ``sections`` once all of them changed, and its size in bytes."""
    t0 = time.perf_counter()
    size = 0
    for _ in range(reps):
        state.touch(*sections)
        size = sum(len(state.section_json(s)) for s in sections)
    return (time.perf_counter() - t0) / reps * 1e3, size


def main() -> None:
    """Fleets of 5, 20 and 50 robots; ``--smoke``: 5 robots and fewer steps, a check that it runs."""
    smoke = "--smoke" in sys.argv
    rows = []
    for n in (5,) if smoke else (5, 20, 50):
        items = envelopes(n, 20 if smoke else 200)
        state = FleetState("bench")
        t0 = time.perf_counter()
        for item in items:
            state.apply(item)
        apply_us = (time.perf_counter() - t0) / len(items) * 1e6
        k = Keys("bench")
        for r in range(n):
            key = k.key(keys.BT_STATUS, f"r{r}")
            changes = [(i, NodeStatus.SUCCESS) for i in range(16)]
            state.apply(Envelope(key, k.parse(key), BtStatus(robot=f"r{r}", tick=1, t=0, root=2, changes=changes)))
            key = k.key(keys.PATH, f"r{r}")
            path = PlannedPath(robot=f"r{r}", seq=1, t=0, goal=Point(x=20, y=4), points=[float(i) for i in range(16)])
            state.apply(Envelope(key, k.parse(key), path))
            key = k.key(keys.BT_BLACKBOARD, f"r{r}")
            state.apply(Envelope(key, k.parse(key), BtBlackboard(robot=f"r{r}", tick=1, t=0, entries=BOARD, full=True)))
        base_ms, _ = frame_cost(state, FRAME[:3])
        frame_ms, size = frame_cost(state, FRAME)
        rows.append({"robots": n, "apply_us_per_msg": round(apply_us, 2), "frame_ms": round(frame_ms, 3),
                     "base_ms": round(base_ms, 3), "frame_kb": round(size / 1024, 1)})  # fmt: skip
    print(f"{'robots':>7} {'apply us/msg':>13} {'frame ms':>9} {'w/o paths+bb':>13} {'frame KiB':>10}")
    for r in rows:
        print(f"{r['robots']:>7} {r['apply_us_per_msg']:>13} {r['frame_ms']:>9} {r['base_ms']:>13} {r['frame_kb']:>10}")
    robot_us = monitor_us()
    print(f"robot side: one BlackboardMonitor.message {robot_us:.1f} us")
    last = rows[-1]
    # messages per second one core can fold, and frames per second it can build, at 50 robots
    print(json.dumps({"robots": last["robots"], "msgs_per_s": round(1e6 / last["apply_us_per_msg"]),
                      "frame_ms": last["frame_ms"], "frame_kb": last["frame_kb"],
                      "bb_monitor_us": round(robot_us, 1)}))  # fmt: skip


if __name__ == "__main__":
    main()
