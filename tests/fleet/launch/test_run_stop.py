"""Ctrl-C or SIGTERM of ``btfleet run`` stops every child within a few seconds and leaves nothing behind."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from tests.conftest import wait_for
from tests.fleet.launch.runhelpers import children_of_run, start_btfleet, summary

# One task released long after the signal comes (a run needs a robot): only a signal ends the run.
IDLE = """
robots = 1
[[task]]
start = [10, 10]
goal = [20, 10]
release_s = 3000
"""


def _stop_and_check(tmp_path: Path, text: str, sig: int, ready: str, robots: bool) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(text)
    out = tmp_path / "results"
    log = tmp_path / "run.log"
    proc = start_btfleet(str(scenario), "--results", str(out), cwd=tmp_path, log=log)
    try:
        wait_for(lambda: ready in log.read_text() or proc.poll() is not None, timeout=120, what=ready)
        assert proc.poll() is None, log.read_text()
        children = children_of_run(proc.pid)
        assert len(children) >= (6 if robots else 4), children  # router, world, 2 stations (+ robots)
        t0 = time.monotonic()
        os.kill(proc.pid, sig)
        code = proc.wait(timeout=20)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 130, log.read_text()
    assert took < 12.0, f"stopping took {took:.1f} s"  # a few seconds, with room for a loaded machine
    assert children_of_run(proc.pid) == []
    text = log.read_text()
    assert "stopping: interrupted" in text and "router: stopped" in text
    assert summary(out)["ended"] == "interrupted"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_signal_stops_every_child(tmp_path: Path, sig: int):
    _stop_and_check(tmp_path, IDLE, sig, "running: tasks 0/1", robots=False)


def test_ctrl_c_mid_run_with_robots_leaves_no_process(tmp_path: Path):
    _stop_and_check(tmp_path, "robots = 2\ntasks_per_robot = 3\n", signal.SIGINT, "robots registered", robots=True)
