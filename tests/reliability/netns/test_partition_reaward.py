"""Three hosts, and the case a partition is feared for: robots on B and C, host B cut off for 30 simulated
seconds while one of its robots holds a task. The station re-awards that task to a robot it can hear (on C)
once the holder has been silent for the lease and margin; the robot on B, cut off, has stopped by its own
lease, and when it is heard again it never completes (nor advances) the task that went to another robot."""

from __future__ import annotations

import json
import subprocess

import pytest

from protocol.lease import LEASE_S, REAUCTION_MARGIN_S
from tests.conftest import btfleet_cmd
from tests.reliability.netns.test_netns_matrix import SCENARIO, check_cell

FAULTS = "partition:b@15:30"


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.netns
@pytest.mark.timeout(480)
def test_a_robot_cut_off_never_completes_a_task_its_station_gave_to_another(netns_ok, tmp_path):
    out = tmp_path / "results"
    cmd = btfleet_cmd("chaos", str(SCENARIO), "--hosts", "3", "--speed", "10", "--faults", FAULTS, "--seed", "11",
                      "--results", str(out), "--sim-time-limit", "900")  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=420, cwd=tmp_path)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-5000:]
    result = json.loads((out / "chaos.json").read_text())
    check_cell(result, FAULTS)
    placement = result["placement"]
    assert sorted(set(placement.values())) == ["b", "c"], placement
    (outage,) = result["outages"]
    audit = subprocess.run(btfleet_cmd("tasks", "audit", "--db", str(out / "stations" / "s1.db"), "--json"),
                           capture_output=True, text=True, timeout=60).stdout  # fmt: skip
    events = [json.loads(line) for line in audit.splitlines() if line.startswith("{")]
    # the station re-auctioned a B robot's task during the outage, no sooner than the lease + margin
    silent = [e for e in events if "not heard since" in e["reason"] and outage["from"] <= e["t"] <= outage["to"]]
    assert silent, "the station never re-auctioned the cut-off robot's task"
    for e in silent:
        since = float(e["reason"].split("not heard since t=")[1].split()[0])
        assert e["t"] - since >= LEASE_S + REAUCTION_MARGIN_S - 0.25, e
    task = silent[0]["task_id"]
    cut_off = {r for r, h in placement.items() if h == "b"}
    holders = [
        e["robot"] for e in events if e["task_id"] == task and e["state"] == "assigned" and e["t"] > silent[0]["t"]
    ]
    completed = [e for e in events if e["task_id"] == task and e["state"] == "completed"]
    assert len(completed) == 1 and completed[0]["robot"] == holders[-1], (holders, completed)
    # the robot on B: on hold by its lease, or told by its station before its first step; never completed it
    old = next(e["robot"] for e in reversed(events) if e["task_id"] == task and e["t"] <= outage["from"] and e["robot"])
    assert old in cut_off
    log = (out / "logs" / f"robot@{old}.log").read_text()
    if completed[0]["robot"] != old:
        assert f"{task} completed" not in log, f"{old} completed {task} after it was re-awarded"
    print(
        f"{task}: held by {old} on B when B was cut off at t={outage['from']:g}; re-auctioned at "
        f"t={silent[0]['t']:g}; completed by {completed[0]['robot']} (holders after: {holders}); "
        f"converged {result['convergence'][0]['converged_s']} s after the heal; {result['wall_s']} s wall"
    )
