"""The chaos matrix: small fleets, short runs, fixed seeds, one fault (or two) per cell; every invariant must hold.

Each cell is a real ``btfleet chaos`` run (router, world, station and three robots as OS processes) of
``scenarios/chaos-ci.toml``. The table in docs/reliability.md comes from these cells.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from tests.conftest import btfleet_cmd

SCENARIO = Path(__file__).parent / "scenarios" / "chaos-ci.toml"
CELLS = {
    "loss-0": "none",
    "loss-10": "loss=0.1",
    "loss-20": "loss=0.2",
    "loss-40": "loss=0.4",
    "robot-killed": "kill-robot@8",
    "robot-hung-5s": "hang-robot@8:5",
    "station-restarted": "kill-station@5:1",
    "loss-20+robot-killed": "loss=0.2; kill-robot@8",
    # the first completion (t=26.4 without faults) while the station is down: robots must re-send it until
    # the station is back (a lockstep world runs on without it, many simulated seconds per wall second)
    "station-down-at-a-completion": "kill-station@25.5:15",
    "world-restarted": "restart-world@8:1",
    "robot-killed+world-restarted": "kill-robot@8; restart-world@20:1",
    # the world restarts while a robot is stopped (SIGSTOP 5 s; in lockstep the clock waits for it, so both
    # at t=8, in this order): the new world waits up to its lockstep timeout for the hung robot, which
    # registers again (resumed) when it wakes
    "robot-hung+world-restarted": "hang-robot:r1@8:5; restart-world@8:1",
}


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.parametrize("cell", list(CELLS))
def test_chaos_cell_keeps_every_invariant(tmp_path, cell):
    out = tmp_path / "results"
    cmd = btfleet_cmd("chaos", str(SCENARIO), "--faults", CELLS[cell], "--seed", "11", "--results", str(out),
                      "--sim-time-limit", "900")  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-4000:]
    figures = json.loads(proc.stdout.strip().splitlines()[-1])
    result = json.loads((out / "chaos.json").read_text())
    assert result["held"] and figures["runs_all_held"] == 1, result["report"]
    assert result["tasks"]["total"] == result["tasks"]["completed"] == 4, result["report"]
    injected = [f["fault"] for f in result["injected"]]
    logs = list((out / "logs").glob("*.log"))
    if "loss=" in CELLS[cell]:  # every process injected the loss on its own sends
        with_loss = [p for p in logs if "test-only faults: drop=" in p.read_text()]
        assert len(with_loss) == 5, [p.name for p in with_loss]
    if "kill-robot" in CELLS[cell]:
        kill = next(f for f in result["injected"] if f["fault"] == "kill-robot")
        assert kill["holding"] != "-", "the robot killed held a task"
        assert "robot@" in text and "killed on purpose: robot@" in result["report"]
    if "hang-robot" in CELLS[cell]:
        assert [f for f in injected if f in ("hang-robot", "resumed")] == ["hang-robot", "resumed"]
    if "kill-station" in CELLS[cell]:
        assert injected == ["kill-station", "restarted"]
        assert "kept over 1 restart(s)" in result["report"] and "0 task(s) kept" not in result["report"]
    if "restart-world" in CELLS[cell]:
        assert sorted(f for f in injected if f not in ("kill-robot", "hang-robot", "resumed")) == [
            "restart-world",
            "restarted",
        ]
        # the new world took over the fleet's time, and every robot still alive registered with it again
        new_world = (out / "logs" / "world~1.log").read_text()
        assert "world restart: resuming at step" in new_world and "lockstep: resuming at step" in new_world
        killed = {f["process"] for f in result["injected"] if f["fault"] == "kill-robot"}
        for log in (p for p in logs if p.name.startswith("robot@") and p.stem not in killed):
            assert "world restarted (epoch" in log.read_text() and "registered again at" in log.read_text(), log.name
            assert f"registered {log.stem.split('@')[1]} at" in new_world
        if "hang-robot" in CELLS[cell]:  # restarted while the robot was stopped; it registered again on waking
            assert injected == ["hang-robot", "restart-world", "restarted", "resumed"], injected
    print(f"| {cell} | {CELLS[cell]} | {result['tasks']['completed']}/{result['tasks']['total']} | "
          f"{sum(i['held'] for i in result['invariants'])}/5 | {result['wall_s']} s |")  # fmt: skip
