"""``--profile seed`` end to end: ``btfleet run`` hands it to every station and robot, and the default scenario
runs to completion with chapter 3's knobs in effect (what the processes logged and the run recorded)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from fleet.launch import fleetfile
from tests.conftest import REPO, btfleet_cmd
from tests.fleet.launch.runhelpers import events, run_btfleet, summary


@pytest.mark.e2e
def test_btfleet_run_profile_seed_runs_the_default_scenario_to_completion(tmp_path: Path):
    out = tmp_path / "results"
    result = run_btfleet("--profile", "seed", "--results", str(out), "--sim-time-limit", "1500", cwd=tmp_path,
                         timeout=400)  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    s = summary(out)
    assert s["profile"] == "seed" and json.loads((out / "scenario.json").read_text())["profile"] == "seed"
    assert s["tasks"]["completed"] == s["tasks"]["total"] == 6 and s["tasks"]["failed"] == 0
    logs = {p.stem: p.read_text() for p in (out / "logs").glob("robot@*.log")}
    assert sorted(logs) == ["robot@r1", "robot@r2", "robot@r3"]
    for text in logs.values():
        assert "CID " in text and "(4-20-20-2, 0 rows)" in text  # the seed's network, from its packaged weights
        assert " after s" not in text and "queued after" not in text  # no BID chained after a current task
    # Committed robots were asked (stations announce to everyone alive) and answered without a BID.
    assert any("CANNOT committed to" in text for text in logs.values())
    assert not [e for e in events(out) if "joint close" in str(e.get("reason", ""))], "a joint close in the seed"


def test_a_fleet_file_hands_its_profile_to_every_process_and_refuses_an_unknown_one():
    doc = {"name": "f", "profile": "seed", "process": {"router": {"command": "btfleet router"},
                                                       "robot": {"command": "btfleet robot --id {instance}",
                                                                 "instances": ["r1"]}}}  # fmt: skip
    plan = fleetfile.parse(doc, "f.toml")
    assert {p.name: p.env["BTFLEET_PROFILE"] for p in plan.processes} == {"router": "seed", "robot@r1": "seed"}
    plain = fleetfile.parse({k: v for k, v in doc.items() if k != "profile"}, "f.toml")
    assert all("BTFLEET_PROFILE" not in p.env for p in plain.processes)
    with pytest.raises(fleetfile.FleetFileError, match=r"f.toml: profile: .*\(use default or seed\)"):
        fleetfile.parse({**doc, "profile": "paper"}, "f.toml")


def test_btfleet_station_refuses_an_unknown_profile_in_one_line():
    out = subprocess.run(btfleet_cmd("station", "--id", "s1", "--pose", "1,1", "--profile", "paper"), cwd=REPO,
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert out.returncode == 2 and "--profile: profile 'paper': use default or seed" in out.stderr
    assert "Traceback" not in out.stderr
