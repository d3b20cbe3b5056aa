"""The floor of a lockstep step: the clock handshake alone, with no simulation or decisions behind it.

A router and N participant processes (real Zenoh sessions, btfleet's own ``Node``) exchange exactly
the messages one lockstep step of a fleet exchanges, and nothing else:

- the coordinator (standing in for the world) publishes a ``Clock`` and, for each robot, a
  ``RobotState`` with a 32-ray scan, then waits for every ``StepDone`` of the step;
- a robot participant waits for the clock and its state, publishes a ``VelocityCommand`` and its
  ``StepDone``; a station or the runner answers the clock with ``StepDone`` only.

Steps per wall second here bound what a real fleet of the same size can reach on this machine; the
figure is printed as "x real time" at the lockstep step of ``btfleet run`` (0.2 s). ``--fleet-run``
also runs ``btfleet run`` with the same number of robots and prints the ratio of its speed to the floor
in the same run.

Usage: ``python bench/lockstep_floor.py [--robots 10] [--others 3] [--steps 2000] [--fleet-run]``.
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
sys.path.insert(0, str(REPO))

from fleet.run.procs import free_port  # noqa: E402
from protocol import keys  # noqa: E402
from protocol.messages import Clock, ClockMode, Pose, RangeScan, RobotState, StepDone, VelocityCommand  # noqa: E402
from protocol.transport import Envelope, Node, TransportSettings  # noqa: E402
from tests.listen import envelopes  # noqa: E402

DT = 0.2  # btfleet run's lockstep step
SCAN = RangeScan(angle_min=-3.14159, angle_increment=6.28318 / 32, range_max=5.0, ranges=[5.0] * 32)


def participant(fleet: str, endpoint: str, role: str, pid: str) -> None:
    """Answer every clock (and, for a robot, its state) until the coordinator says step -1."""
    node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, role, pid)
    node.subscribe(node.keys.key(keys.CLOCK, "world"))
    if role == "robot":
        node.subscribe(node.keys.key(keys.ROBOT_STATE, "world", pid))
    clock_step = state_step = done = -1
    print("ready", flush=True)
    while True:
        for item in envelopes(node, 1.0):
            if isinstance(item.msg, Clock):
                clock_step = item.msg.step
            elif isinstance(item.msg, RobotState):
                state_step = item.msg.step
        if clock_step == 10**9:
            break
        if clock_step > done and (role != "robot" or state_step >= clock_step):
            if role == "robot":
                node.publish(keys.CMD_VEL, VelocityCommand(robot=pid, v=0.1, w=0.0, stamp=clock_step * DT))
            node.publish(keys.STEP_DONE, StepDone(participant=pid, role=role, step=clock_step))
            done = clock_step
    node.close()


def cpu_s(pid: int) -> float:
    """User plus system CPU seconds of a live process."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def coordinate(fleet: str, endpoint: str, robots: list[str], others: list[str], steps: int, procs) -> dict:
    """Run ``steps`` handshakes after 100 of warm-up: steps per wall second and CPU ms per step by role."""
    node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "world", "world")
    for role in ("robot", "station", "client"):
        node.subscribe(node.keys.any_speaker(keys.STEP_DONE, role=role))
    everyone = set(robots) | set(others)
    t0 = cpu0 = None
    roles = ["router"] + ["robot"] * len(robots) + ["other"] * len(others)
    try:
        for step in range(steps + 100):
            if step == 100:
                t0, cpu0 = time.perf_counter(), [cpu_s(p.pid) for p in procs] + [time.process_time()]
            node.publish(keys.CLOCK, Clock(t=step * DT, step=step, dt=DT, mode=ClockMode.LOCKSTEP))
            for r in robots:
                node.publish(
                    keys.ROBOT_STATE,
                    RobotState(
                        robot=r, pose=Pose(x=1.0, y=1.0), battery_pct=90.0, scan=SCAN, stamp=step * DT, step=step
                    ),
                    subject=r,
                )
            waiting, deadline = set(everyone), time.monotonic() + 10.0
            while waiting:
                if time.monotonic() > deadline:
                    raise SystemExit(f"step {step}: no StepDone from {sorted(waiting)}")
                node.inbox.wait(0.5)
                for item in node.inbox.drain():
                    if isinstance(item, Envelope) and isinstance(item.msg, StepDone) and item.msg.step == step:
                        waiting.discard(item.msg.participant)
        wall = time.perf_counter() - t0
        cpu = [b - a for a, b in zip(cpu0, [cpu_s(p.pid) for p in procs] + [time.process_time()], strict=True)]
        per_step = {}
        for role, c in zip([*roles, "coordinator"], cpu, strict=True):
            per_step[role] = per_step.get(role, 0.0) + c * 1e3 / steps
        per_step = {r: round(v / (roles.count(r) or 1), 3) for r, v in per_step.items()}
        return {
            "steps_per_s": steps / wall,
            "cpu_ms_per_step": per_step,
            "cpu_ms_per_step_total": round(sum(cpu) * 1e3 / steps, 2),
        }
    finally:
        node.publish(keys.CLOCK, Clock(t=0.0, step=10**9, dt=DT, mode=ClockMode.LOCKSTEP))
        time.sleep(0.3)
        node.close()


def floor(n_robots: int, n_others: int, steps: int) -> dict:
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    fleet = f"floor{os.getpid()}"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    procs = [subprocess.Popen([sys.executable, str(REPO / "cli.py"), "router", "--listen", endpoint],
                              stdout=subprocess.PIPE, text=True, env=env)]  # fmt: skip
    try:
        procs[0].stdout.readline()  # "router ready on ..."
        robots = [f"r{i + 1}" for i in range(n_robots)]
        others = [f"o{i + 1}" for i in range(n_others)]
        for role, ids in (("robot", robots), ("station", others)):
            for pid in ids:
                cmd = [sys.executable, __file__, "--participant", pid, "--role", role, "--endpoint", endpoint,
                       "--fleet", fleet]  # fmt: skip
                procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env))
        for p in procs[1:]:
            p.stdout.readline()
        time.sleep(0.5)  # subscriptions reach the router
        return coordinate(fleet, endpoint, robots, others, steps, procs)
    finally:
        for p in procs[1:]:
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()
        procs[0].terminate()
        procs[0].wait(5)


def fleet_speed(n_robots: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="btfleet-floor-") as tmp:
        cmd = [sys.executable, str(REPO / "cli.py"), "run", "--progress", "plain", "--results", tmp, "--robots",
               str(n_robots), "--tasks-per-robot", "1", "--seed", "3", "--lockstep"]  # fmt: skip
        subprocess.run(cmd, capture_output=True, timeout=1800, env={**os.environ, "PYTHONPATH": str(REPO)})
        s = json.loads((Path(tmp) / "summary.json").read_text())
        steps = s["makespan_s"] / DT
        cpu = s["wall"]["cpu_s"]
        by_role = {"router": cpu["router"], "world": cpu["world"], "runner": cpu["runner"]}
        for role in ("robot", "station"):
            mine = [v for k, v in cpu.items() if k.startswith(role + "@")]
            by_role[role] = sum(mine) / max(len(mine), 1)
        per_step = {r: round(v * 1e3 / steps, 3) for r, v in by_role.items()}
        return {"x": s["sim_over_wall"], "cpu_ms_per_step": per_step,
                "cpu_ms_per_step_total": round(sum(cpu.values()) * 1e3 / steps, 2)}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=10)
    ap.add_argument("--others", type=int, default=3, help="clock-only participants (stations and the runner)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--fleet-run", action="store_true", help="also run btfleet run with as many robots")
    ap.add_argument("--participant"), ap.add_argument("--role"), ap.add_argument("--endpoint")
    ap.add_argument("--fleet")
    ap.add_argument("--smoke", action="store_true", help="2 robots, 1 other, 50 steps: a check that it runs")
    a = ap.parse_args()
    if a.smoke:
        a.robots, a.others, a.steps = 2, 1, 50
    if a.participant:
        return participant(a.fleet, a.endpoint, a.role, a.participant)
    out = {"cpus": os.cpu_count(), "load_avg_1m_at_start": round(os.getloadavg()[0], 2), "dt": DT,
           "robots": a.robots, "others": a.others}  # fmt: skip
    got = floor(a.robots, a.others, a.steps)
    rate = got["steps_per_s"]
    out.update(floor_steps_per_s=round(rate, 1), floor_x_real_time=round(rate * DT, 1))
    out.update(floor_cpu_ms_per_step=got["cpu_ms_per_step"], floor_cpu_ms_per_step_total=got["cpu_ms_per_step_total"])
    print(f"handshake only, {a.robots} robots + {a.others} others: {rate:.0f} steps/s = "
          f"{rate * DT:.1f}x real time at {DT} s steps; CPU ms per step {got['cpu_ms_per_step']} "
          f"(all {got['cpu_ms_per_step_total']})", flush=True)  # fmt: skip
    if a.fleet_run:
        fleet = fleet_speed(a.robots)
        speed = fleet["x"]
        out.update(fleet_x_real_time=round(speed, 1), fleet_over_floor=round(speed / (rate * DT), 2))
        out.update(
            fleet_cpu_ms_per_step=fleet["cpu_ms_per_step"], fleet_cpu_ms_per_step_total=fleet["cpu_ms_per_step_total"]
        )
        print(f"btfleet run --robots {a.robots} --tasks-per-robot 1 --seed 3: {speed:.1f}x real time, "
              f"{speed / (rate * DT):.0%} of the floor; CPU ms per step {fleet['cpu_ms_per_step']} "
              f"(all {fleet['cpu_ms_per_step_total']}, start-up included)")  # fmt: skip
    print(json.dumps(out))


if __name__ == "__main__":
    main()
