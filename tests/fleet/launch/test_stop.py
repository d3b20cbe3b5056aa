"""Stopping leaves nothing behind: Ctrl-C or SIGTERM of a foreground ``up``, and a supervisor killed with -9."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest

from fleet.launch import proctab
from tests.conftest import btfleet_cmd, wait_for
from tests.fleet.launch.conftest import TEST_ENV, alive, btfleet, by_name, ps_json, wait_gone, write_fleet
from tests.fleet.launch.fleetfiles import FORKER, fleet_toml, helper, ready

pytestmark = pytest.mark.e2e


def _fleet(fleet: str, workdir) -> str:
    """A forker, a process that ignores SIGTERM, and a crasher waiting 5 s to be restarted."""
    return fleet_toml(fleet, stop_grace_s=1, processes={
        "forker": FORKER,
        "stubborn": helper("stubborn", ready=ready("stubborn ready"), after=["forker"]),
        "crasher": helper("crasher", f"{workdir}/runs.txt", "1", restart="on-failure", backoff_s=5),
    })  # fmt: skip


def _running_state(run_dir, timeout=40.0) -> dict:
    def running():
        try:
            state = json.loads((run_dir / "state.json").read_text())
        except (OSError, ValueError):
            return None
        return state if state["supervisor"]["state"] == "running" else None

    return wait_for(running, timeout=timeout, interval=0.1, what="the fleet to be running")


def _grandchild(run_dir) -> int:
    text = (run_dir / "logs" / "forker.log").read_text()
    return int(next(line for line in text.splitlines() if line.startswith("forker")).split()[-1])


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_foreground_up_stops_every_child_on_signal(workdir, fleet, sig):
    path = write_fleet(workdir / "fleet.toml", _fleet(fleet, workdir))
    run_dir = workdir / "runs" / fleet
    # Its own session, like a shell's foreground job: Ctrl-C goes to the whole process group.
    up = subprocess.Popen(
        btfleet_cmd("up", str(path), "--foreground"),
        cwd=workdir,
        env={**os.environ, **TEST_ENV},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        state = _running_state(run_dir)
        assert state["supervisor"]["pid"] == up.pid and state["supervisor"]["foreground"]
        pids = [p["pid"] for p in state["processes"] if p["state"] == "running"]
        grandchild = _grandchild(run_dir)
        assert len(pids) >= 2 and all(alive(p) for p in [*pids, grandchild])
        sent = time.monotonic()
        os.killpg(up.pid, sig) if sig == signal.SIGINT else up.send_signal(sig)
        code = up.wait(timeout=15)
        took = time.monotonic() - sent
    finally:
        if up.poll() is None:
            up.kill()
            up.wait()
    err = up.stderr.read()
    assert code == 0, err
    assert took < 5.0, f"stopping took {took:.1f} s"
    assert wait_gone([*pids, grandchild], 1.0) == [], "a child outlived the supervisor"
    assert "stubborn: still running after 1 s: SIGKILL" in err  # it ignored SIGTERM
    assert f"{signal.Signals(sig).name}: stopping" in err
    final = by_name(json.loads((run_dir / "state.json").read_text()))
    assert {p["state"] for p in final.values()} == {"stopped"}


def test_down_cleans_up_after_a_killed_supervisor(workdir, fleet):
    path = write_fleet(workdir / "fleet.toml", _fleet(fleet, workdir))
    run_dir = workdir / "runs" / fleet
    up = btfleet("up", str(path), cwd=workdir, timeout=90)
    assert up.returncode == 0, up.stderr
    state = ps_json(run_dir, workdir)
    sup = state["supervisor"]["pid"]
    forker = by_name(state)["forker"]["pid"]
    grandchild = _grandchild(run_dir)
    assert proctab.info(grandchild).pgid == forker  # same process group as its parent

    os.kill(sup, signal.SIGKILL)
    # PR_SET_PDEATHSIG: the supervisor's own children die with it ...
    assert wait_gone([sup, forker], 5.0) == []
    after = ps_json(run_dir, workdir)
    assert not after["supervisor"]["alive"]
    assert by_name(after)["forker"]["state"] == "lost"
    # ... and `down` finds what is left in their process groups (here the forker's child) by itself.
    assert alive(grandchild)
    down = btfleet("down", "--run-dir", str(run_dir), cwd=workdir)
    assert down.returncode == 0, down.stderr
    assert "stopped by hand" in down.stdout and "forker" in down.stdout
    assert wait_gone([grandchild], 2.0) == []
    again = btfleet("down", "--run-dir", str(run_dir), cwd=workdir)
    assert again.returncode == 0 and "nothing running" in again.stdout
