"""``btfleet run`` end to end with real routers, worlds, stations and robots: completion, determinism, kill -9.

Small scenarios in lockstep keep these quick: two or three robots, short tasks on ``paper``.
"""

from __future__ import annotations

import collections
import json
import os
import re
import signal
from pathlib import Path

import pytest

from fleet.run.results import WALL_KEYS
from tests.conftest import wait_for
from tests.fleet.launch.runhelpers import children_of_run, events, run_btfleet, start_btfleet, summary

SMALL = """
name = "small"
seed = 5
robots = 2
[generate]
min_task_m = 6
[[task]]
start = [8, 6]
goal = [12, 10]
[[task]]
start = [44, 42]
goal = [40, 38]
[[task]]
start = [9, 12]
goal = [14, 4]
release_s = 5
"""


def _check_consistent(out: Path) -> tuple[dict, list[dict]]:
    s, evs = summary(out), events(out)
    kinds = collections.Counter(e["kind"] for e in evs)
    assert all(isinstance(e["t"], (int, float)) and "kind" in e for e in evs)
    assert [e["t"] for e in evs if not e.get("wall")] == sorted(e["t"] for e in evs if not e.get("wall"))
    assert s["tasks"]["total"] == kinds["submitted"]
    assert s["tasks"]["completed"] == kinds["completed"] == len({e["task_id"] for e in evs if e["kind"] == "completed"})
    assert s["tasks"]["failed"] == kinds["failed"]
    assert s["help_calls"] == kinds["help"]
    completed_t = [e["t"] for e in evs if e["kind"] == "completed"]
    assert s["makespan_s"] == pytest.approx(max(completed_t, default=0.0))
    awarded = {e["task_id"] for e in evs if e["kind"] == "award"}
    assert {e["task_id"] for e in evs if e["kind"] == "completed"} <= awarded  # nothing completes unawarded
    by_robot = collections.Counter(e["robot"] for e in evs if e["kind"] == "completed")
    assert {r: v["tasks_completed"] for r, v in s["robots"].items() if v["tasks_completed"]} == dict(by_robot)
    assert s["distance_m"]["total"] == pytest.approx(sum(s["distance_m"]["per_robot"].values()))
    for key in ("tasks", "help_calls", "makespan_s", "distance_m", "predictions", "collisions", "messages",
                "wall_s", "sim_over_wall", "robot_peak_rss_mb", "seed", "lockstep"):  # fmt: skip
        assert key in s
    return s, evs


def test_default_scenario_runs_to_completion(tmp_path: Path):
    out = tmp_path / "results"
    result = run_btfleet("--results", str(out), "--sim-time-limit", "1500", cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    s, _ = _check_consistent(out)
    assert s["tasks"] == {"total": 6, "completed": 6, "transferred": s["tasks"]["transferred"], "failed": 0, "lost": 0}
    assert s["lockstep"] is True and s["distance_m"]["total"] > 50
    assert len(s["predictions"]) == 6 and all(p["dT_actual_min"] > 0 for p in s["predictions"])
    assert all(0 < mb < 1000 for mb in s["robot_peak_rss_mb"].values())
    assert sorted(p.name for p in (out / "cid").glob("*.db")) == ["r1.db", "r2.db", "r3.db"]
    assert f"results in {out}" in result.stdout and "6/6 completed" in result.stdout
    # One rate: the summary's divides its own figures, and the progress line's last one is the same.
    assert s["sim_over_wall"] == pytest.approx(s["sim_time_s"] / s["run_wall_s"], rel=0.01)
    rates = re.findall(r"sim [\d.]+ s \(([\d.]+)x\)", result.stdout)
    assert rates and float(rates[-1]) == pytest.approx(s["sim_over_wall"], rel=0.1), result.stdout[-2000:]


def _without_wall(s: dict) -> dict:
    return {k: v for k, v in s.items() if k not in WALL_KEYS}


@pytest.mark.parametrize("robots", [2, 5])
def test_lockstep_same_seed_same_events_and_summary(tmp_path: Path, robots: int):
    """Five robots start beside each other: each one's first scan shows the others, and both stations
    hear every robot join, whatever order their processes started in."""
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL.replace("robots = 2", f"robots = {robots}"))
    runs = []
    for name in ("a", "b"):
        out = tmp_path / name
        result = run_btfleet(str(scenario), "--results", str(out), "--sim-time-limit", "600", cwd=tmp_path)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        runs.append(_check_consistent(out))
    (sa, ea), (sb, eb) = runs
    assert sa["tasks"]["completed"] == 3
    sim_a = [json.dumps(e, sort_keys=True) for e in ea if not e.get("wall")]
    sim_b = [json.dumps(e, sort_keys=True) for e in eb if not e.get("wall")]
    assert sim_a == sim_b
    assert _without_wall(sa) == _without_wall(sb)


def test_kill_9_of_a_robot_mid_run_still_completes_every_task(tmp_path: Path):
    scenario = tmp_path / "long.toml"
    scenario.write_text(
        SMALL.replace("[[task]]\nstart = [8, 6]\ngoal = [12, 10]", "[[task]]\nstart = [8, 6]\ngoal = [44, 30]")
    )
    out = tmp_path / "results"
    log = tmp_path / "run.log"
    proc = start_btfleet(str(scenario), "--results", str(out), "--sim-time-limit", "1200", cwd=tmp_path, log=log)
    try:
        # The robot holding the long task (s1's first) is killed once it is under way.
        station_log = out / "logs" / "station@s1.log"

        def underway() -> str | None:
            text = station_log.read_text() if station_log.exists() else ""
            return next((ln for ln in text.splitlines() if "s1-0001 underway: " in ln), None)

        line = wait_for(underway, timeout=120, interval=0.2, what="s1-0001 under way")
        robot = line.split("s1-0001 underway: ", 1)[1].split()[0].rstrip(":")
        pid = _pid_of(proc.pid, robot)
        os.kill(pid, signal.SIGKILL)
        code = proc.wait(timeout=240)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = log.read_text()
    assert code == 1, text[-3000:]  # a process crashed: the run says so
    assert f"CRASH robot@{robot}" in text and "killed by SIGKILL" in text
    s, evs = _check_consistent(out)
    assert s["tasks"]["completed"] == s["tasks"]["total"] == 3, text[-3000:]
    done_by = {e["task_id"]: e["robot"] for e in evs if e["kind"] == "completed"}
    assert done_by["s1-0001"] != robot
    assert s["crashes"][0]["name"] == f"robot@{robot}"
    assert children_of_run(proc.pid) == []


def _pid_of(runner_pid: int, robot: str) -> int:
    for pid in children_of_run(runner_pid):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        is_robot = b"robot" in cmd or b"robot_agent" in cmd
        if is_robot and b"--id" in cmd and cmd[cmd.index(b"--id") + 1] == robot.encode():
            return pid
    raise AssertionError(f"no process for robot {robot}")
