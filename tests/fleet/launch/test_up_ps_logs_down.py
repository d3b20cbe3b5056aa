"""``btfleet up / ps / logs / down`` on a real fleet, each command a separate process sharing only the run dir.

The fleet: a real router (ready on its log line), ``btfleet protocol spy``, a member that
holds a liveliness token and publishes, a crasher restarted with back-off until it is
given up, a ``no``-policy process that fails once, and a process with a child of its own.
"""

from __future__ import annotations

import itertools
import os
import re
import subprocess

import pytest

from tests.conftest import btfleet_cmd, free_port, read_line_with, wait_for
from tests.fleet.launch.conftest import TEST_ENV, alive, btfleet, by_name, ps_json, wait_gone, write_fleet
from tests.fleet.launch.fleetfiles import FORKER, fleet_toml, helper, ready

pytestmark = pytest.mark.e2e


def fleet_file(workdir, fleet: str, port: int) -> str:
    endpoint = f"tcp/127.0.0.1:{port}"
    return fleet_toml(fleet, connect=[endpoint], stop_grace_s=3, processes={
        "router": {"command": f"btfleet router --listen {endpoint}", "ready": ready("router ready")},
        "spy": {"command": "btfleet protocol spy", "after": ["router"], "restart": "on-failure"},
        "member": helper("member", "robot", "m1", after=["router"], alive="robot/m1", ready=ready("alive")),
        "crasher": helper("crasher", f"{workdir}/crasher.runs", "3", restart="on-failure", max_restarts=3,
                          backoff_s=0.4, backoff_max_s=1.0),
        "once": helper("crasher", f"{workdir}/once.runs", "4", restart="no"),
        "forker": FORKER,
    })  # fmt: skip


def test_up_ps_logs_down_from_separate_terminals(workdir, fleet):
    path = write_fleet(workdir / "fleet.toml", fleet_file(workdir, fleet, free_port()))
    run_dir = workdir / "runs" / fleet  # the default: ./runs/<name>, relative to where `up` ran
    up = btfleet("up", str(path), cwd=workdir, timeout=90)
    assert up.returncode == 0, up.stdout + up.stderr
    assert re.search(r"^router\s+router\s+\d+\s+running", up.stdout, re.M), up.stdout
    strays = _check_running_fleet(run_dir, workdir)

    state = ps_json(run_dir, workdir)
    procs = by_name(state)
    assert state["supervisor"]["state"] == "stopped" and not state["supervisor"]["alive"]
    assert {p["state"] for p in procs.values()} <= {"stopped", "failed"}, procs
    pids = [p["pid"] for p in procs.values() if p["pid"]] + [state["supervisor"]["pid"]]
    assert wait_gone(pids + strays, 1.0) == [], "down left processes behind"


def _check_running_fleet(run_dir, workdir):
    # `ps` from another terminal: everything started; the member's liveliness token is seen.
    state = ps_json(run_dir, workdir, liveliness=True)
    procs = by_name(state)
    assert state["supervisor"]["alive"] and state["supervisor"]["state"] == "running"
    for name in ("router", "spy", "member", "forker"):
        assert procs[name]["state"] == "running" and alive(procs[name]["pid"]), procs[name]
    assert procs["member"]["liveliness"] is True
    table = btfleet("ps", "--run-dir", str(run_dir), cwd=workdir)
    assert table.returncode == 0
    member_row = next(line for line in table.stdout.splitlines() if line.startswith("member"))
    assert member_row.split()[-1] == "yes" and "running" in member_row

    # `no` policy: one run, failed with its status, never restarted.
    assert procs["once"]["state"] == "failed" and procs["once"]["exit_code"] == 4
    assert procs["once"]["restarts"] == 0

    # on-failure: restarted with growing back-off (0.4, 0.8, 1.0 capped), then given up.
    def given_up():
        crasher = by_name(ps_json(run_dir, workdir))["crasher"]
        return crasher if crasher["state"] == "failed" else None

    crasher = wait_for(given_up, timeout=40, interval=0.3, what="crasher to be given up")
    assert crasher["restarts"] == 3 and crasher["exit_code"] == 3
    assert "gave up after 3 restarts" in crasher["reason"]
    starts = [float(t) for t in (workdir / "crasher.runs").read_text().split()]
    assert len(starts) == 4
    assert len((workdir / "once.runs").read_text().split()) == 1
    sup_log = btfleet("logs", "supervisor", "--run-dir", str(run_dir), "--lines", "200", cwd=workdir).stdout
    delays = [float(d) for d in re.findall(r"crasher: exited with status 3; restarting in ([\d.]+) s", sup_log)]
    assert delays == [0.4, 0.8, 1.0]
    gaps = [b - a for a, b in itertools.pairwise(starts)]
    assert all(gap >= delay for gap, delay in zip(gaps, delays, strict=True)), (gaps, delays)

    # The spy (a supervised process) heard the member through the supervised router.
    spy_log = btfleet("logs", "spy", "--run-dir", str(run_dir), cwd=workdir)
    assert spy_log.returncode == 0 and '"type": "StepDone"' in spy_log.stdout
    router_log = btfleet("logs", "router", "--run-dir", str(run_dir), "--lines", "5", cwd=workdir).stdout
    assert "router ready" in router_log and len(router_log.splitlines()) <= 5
    crasher_log = btfleet("logs", "crasher", "--run-dir", str(run_dir), "--lines", "100", cwd=workdir).stdout
    assert crasher_log.count("crasher run, exiting with 3") == 4 and "(restart 3)" in crasher_log
    unknown = btfleet("logs", "nosuch", "--run-dir", str(run_dir), cwd=workdir)
    assert unknown.returncode == 2 and "no process named 'nosuch'" in unknown.stderr and "member" in unknown.stderr

    # `logs -f` follows new lines, and ends by itself once the fleet is down.
    follow = subprocess.Popen(
        btfleet_cmd("logs", "member", "-f", "--lines", "0", "--run-dir", str(run_dir)),
        cwd=workdir,
        env={**os.environ, **TEST_ENV},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert read_line_with(follow, "tick", timeout=20).startswith("tick")
        grandchild = int(_forker_line(run_dir, workdir).split()[-1])
        assert alive(grandchild)
        down = btfleet("down", "--run-dir", str(run_dir), cwd=workdir)
        assert down.returncode == 0, down.stderr
        assert "stopped the supervisor" in down.stdout
        assert follow.wait(timeout=10) == 0
    finally:
        if follow.poll() is None:
            follow.kill()
            follow.wait()
    assert wait_gone([grandchild], 2.0) == [], "the forker's child outlived `down`"
    return [grandchild]


def _forker_line(run_dir, workdir) -> str:
    log = btfleet("logs", "forker", "--run-dir", str(run_dir), cwd=workdir).stdout
    return next(line for line in log.splitlines() if line.startswith("forker"))


def test_second_up_on_a_running_run_dir_is_refused(workdir, fleet):
    path = write_fleet(
        workdir / "fleet.toml", fleet_toml(fleet, stop_grace_s=1, processes={"sleeper": helper("stubborn")})
    )
    run_dir = workdir / "run"
    first = btfleet("up", str(path), "--run-dir", str(run_dir), cwd=workdir)
    assert first.returncode == 0, first.stderr
    second = btfleet("up", str(path), "--run-dir", str(run_dir), cwd=workdir)
    assert second.returncode == 1 and "already supervised" in second.stderr
    state = ps_json(run_dir, workdir)
    assert by_name(state)["sleeper"]["state"] == "running"
    by_file = btfleet("ps", "--file", str(path), "--run-dir", str(run_dir), cwd=workdir)
    assert by_file.returncode == 0 and "sleeper" in by_file.stdout
    down = btfleet("down", "--run-dir", str(run_dir), cwd=workdir)
    assert down.returncode == 0
    again = btfleet("down", "--run-dir", str(run_dir), cwd=workdir)
    assert again.returncode == 0 and "nothing running" in again.stdout


def test_failed_start_reports_the_process_and_leaves_nothing_running(workdir, fleet):
    processes = {
        "early": helper("stubborn"),
        "never": helper("stubborn", ready=ready("a line it never prints", timeout_s=1)),
        "later": helper("stubborn", after=["never"]),
    }
    path = write_fleet(workdir / "fleet.toml", fleet_toml(fleet, stop_grace_s=1, processes=processes))
    up = btfleet("up", str(path), cwd=workdir, timeout=60)
    assert up.returncode == 1
    assert "never failed to start: not ready after 1 s" in up.stdout
    assert "last lines of never" in up.stderr and "stubborn ready" in up.stderr
    state = ps_json(workdir / "runs" / fleet, workdir)
    procs = by_name(state)
    assert state["supervisor"]["state"] == "failed" and not state["supervisor"]["alive"]
    assert procs["later"]["pid"] is None and procs["early"]["state"] == "stopped"
    assert wait_gone([p["pid"] for p in procs.values() if p["pid"]], 1.0) == []
