"""The namespace matrix: the chaos fleet (``scenarios/chaos-ci.toml``: 3 robots, 1 station, 4 tasks) over
two network-namespace hosts, world and station on A, robots on B, routers over TCP and over mutual TLS
with access control; one link fault per cell, every invariant checked after the run.

Each cell is a real ``btfleet chaos --hosts 2`` process. The clock runs free (``--speed``), so a fault's
simulated seconds are a known share of wall time; the long partition runs faster. docs/reliability.md
("The namespace matrix") has the table these cells print.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from fleet.chaos.hosts import FLAP_EVERY_S
from tests.conftest import btfleet_cmd

SCENARIO = Path(__file__).parent.parent / "scenarios" / "chaos-ci.toml"
#: cell -> (faults, --speed)
CELLS = {
    "partition-5s": ("partition:b@15:5", 10),
    "partition-15s": ("partition:b@15:15", 10),
    "partition-60s": ("partition:b@15:60", 20),
    "loss-30pct-b-to-a": ("link-loss:b=0.3@10:40", 10),
    # 200 ms each way is 0.4 s simulated at 2x: at 10x it would be 2 s, as long as a bid window
    "delay-200ms-jitter-50ms": ("link-delay:b=200~50", 2),
    # at 2x the runner's 0.1 s polls are 0.2 s simulated: fine enough for 1 s outages
    "flapping-1s-every-5s": ("flap:b@10:20", 2),
}
NAMES = [
    "every task completed or failed with a reason",
    "no task completed twice",
    "no task lost across a station restart",
    "no process crashed except those killed on purpose",
    "every task completed exactly once",
    "no two robots held a task at the same simulated time",
    "no award accepted after its task was re-auctioned",
    "a partitioned robot stops and holds (lease rule)",
]


def run_cell(tmp_path: Path, faults: str, speed: float, *extra: str) -> tuple[dict, str]:
    out = tmp_path / "results"
    cmd = btfleet_cmd("chaos", str(SCENARIO), "--faults", faults, "--seed", "11", "--results", str(out),
                      "--sim-time-limit", "900", "--speed", f"{speed:g}", *extra)  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=420, cwd=tmp_path)
    text = proc.stdout + proc.stderr
    result = json.loads((out / "chaos.json").read_text()) if (out / "chaos.json").exists() else {}
    assert proc.returncode == 0, text[-5000:]
    return result, text


def check_cell(result: dict, faults: str) -> None:
    assert result["held"], result["report"]
    assert result["tasks"]["total"] == result["tasks"]["completed"] == 4, result["report"]
    names = [i["name"] for i in result["invariants"]]
    assert all(n in names for n in NAMES) and any(n.startswith("converged within") for n in names), names
    assert result["namespaces_left"] == [], "the run removed its namespaces"
    for robot, host in result["placement"].items():  # each robot ran in its host's namespace
        assert result["robots_found_in"][robot].endswith(f"-{host}"), result["robots_found_in"]
    kinds = [f["fault"] for f in result["injected"]]
    if faults.startswith("partition"):
        seconds = float(faults.rsplit(":", 1)[1])
        assert kinds == ["link-down", "link-up"], kinds
        (outage,) = result["outages"]
        assert abs(outage["to"] - outage["from"] - seconds) < 1.0, outage
        assert all(c["converged_s"] is not None for c in result["convergence"]), result["convergence"]
    if faults.startswith("flap"):
        window = float(faults.rsplit(":", 1)[1])  # down for FLAP_DOWN_S at the start of every FLAP_EVERY_S
        flaps = math.ceil(window / FLAP_EVERY_S)
        assert kinds.count("link-down") == flaps and kinds.count("link-up") == flaps, kinds
        assert all(0.5 <= o["to"] - o["from"] <= 2.0 for o in result["outages"]), result["outages"]
    if faults.startswith("link-loss"):
        over = [f for f in result["injected"] if f["fault"] == "link-loss-over"]
        assert kinds[0] == "link-loss" and (not over or over[0]["dropped"] > 0), result["injected"]
        assert over or "@" not in faults, "the loss ended when its time was over"
    if faults.startswith("link-delay"):
        assert kinds == ["link-delay"], kinds


def table_line(cell: str, faults: str, speed: float, result: dict, transport: str) -> str:
    held = sum(i["held"] for i in result["invariants"])
    conv = [c["converged_s"] for c in result["convergence"] if c["converged_s"] is not None]
    converge = f"{max(conv):g} s" if conv else "-"
    return (f"| {cell} | {transport} | `{faults}` | {speed:g}x | {result['tasks']['completed']}/"
            f"{result['tasks']['total']} | {held}/{len(result['invariants'])} | {converge} | "
            f"{result['sim_time_s']} s | {result['wall_s']} s |")  # fmt: skip


_PARAMS = [(cell, transport) for cell in CELLS for transport in ("tcp", "tls")]


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.netns
@pytest.mark.timeout(480)
@pytest.mark.parametrize(("cell", "transport"), _PARAMS)
def test_netns_cell_keeps_every_invariant(netns_ok, tmp_path, cell, transport):
    faults, speed = CELLS[cell]
    result, text = run_cell(tmp_path, faults, speed, "--hosts", "2", *(["--tls"] if transport == "tls" else []))
    check_cell(result, faults)
    if transport == "tls":  # the routers really spoke TLS to each other, and the robots were members
        assert result["tls"] and "routers over mutual TLS" in text
    print(table_line(cell, faults, speed, result, transport))
