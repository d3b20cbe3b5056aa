"""``btfleet run --platform ros2``: the whole fleet, every robot driving its simulated body through ROS 2 topics,
completes its tasks and writes the same summary.json fields as the native path."""

from __future__ import annotations

import json
import subprocess

import pytest

from tests.conftest import btfleet_cmd

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def _run(tmp_path, name: str, *extra: str) -> dict:
    out = tmp_path / name
    cmd = btfleet_cmd("run", "--robots", "3", "--tasks-per-robot", "2", "--seed", "3", "--results", str(out),
                      "--progress", "plain", *extra)  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{name}: exit {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return json.loads((out / "summary.json").read_text()) | {"_dir": str(out)}


def _shape(value):
    """The field names of a summary, nested (ids of robots and stations aside), without the values."""
    if isinstance(value, dict):
        return {k: _shape(v) for k, v in value.items() if k != "_dir"}
    if isinstance(value, list):
        return [_shape(value[0])] if value else []
    return type(value).__name__ if value is not None else "null"


def test_a_fleet_on_ros2_completes_its_tasks_with_the_native_summary(tmp_path):
    ros = _run(tmp_path, "ros2", "--platform", "ros2")
    native = _run(tmp_path, "native", "--speed", "20")
    assert ros["tasks"]["completed"] == 6 and ros["tasks"]["failed"] == 0, ros["tasks"]
    assert ros["lockstep"] is False
    assert set(ros) == set(native)
    assert _shape(ros["robots"]) == _shape(native["robots"]) and _shape(ros["tasks"]) == _shape(native["tasks"])
    world_log = (tmp_path / "ros2" / "logs" / "world.log").read_text()
    metrics = json.loads(world_log.split("world metrics ", 1)[1].splitlines()[0])
    for robot in ("r1", "r2", "r3"):
        assert f"robot {robot} on ROS 2 under /{robot}" in world_log
        # a ROS 2 robot sends no btfleet velocity command: every command the world applied came over ROS 2
        assert metrics["robots"][robot]["commands"] > 100, metrics["robots"][robot]
    assert metrics["rejected_commands"] == 0
