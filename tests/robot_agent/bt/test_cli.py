"""``btfleet bt validate/render/simulate`` on every shipped tree, as real processes and through typer."""

from __future__ import annotations

import json
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app
from robot_agent import trees
from tests.conftest import btfleet_cmd

DATA = Path(__file__).parent / "data"
SHIPPED = [*trees.shipped(), DATA / "mission.xml"]
runner = CliRunner()


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(btfleet_cmd("bt", *args), capture_output=True, text=True, timeout=60)


def test_validate_every_shipped_tree_in_one_process():
    proc = run("validate", *map(str, SHIPPED))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(": ok") == len(SHIPPED)


def test_validate_lists_every_error_and_exits_1(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text(
        '<root BTCPP_format="4">\n<BehaviorTree ID="A">\n<Sequence>\n<Nope/>\n<Inverter/>\n'
        "</Sequence>\n</BehaviorTree>\n</root>\n"
    )
    broken = tmp_path / "broken.xml"
    broken.write_text("<root>\n<BehaviorTree>\n</root>\n")
    proc = run("validate", str(bad), str(broken), str(trees.path("robot")))
    assert proc.returncode == 1
    err = proc.stderr.splitlines()
    assert f"{bad}:4: unknown node ID 'Nope': register it or declare it in <TreeNodesModel>" in err
    assert f"{bad}:5: decorator 'Inverter' must have exactly one child, it has 0" in err
    assert any(line.startswith(f"{broken}:3: malformed XML") for line in err)
    assert "robot.xml: ok" in proc.stdout


@pytest.mark.parametrize("tree", SHIPPED, ids=lambda p: p.name)
def test_render_every_format(tree, tmp_path):
    for fmt in ("svg", "tex", "dot", "txt"):
        out = tmp_path / f"tree.{fmt}"
        result = runner.invoke(app, ["bt", "render", str(tree), "-o", str(out)])
        assert result.exit_code == 0, result.output
        assert out.stat().st_size > 100
    ET.fromstring((tmp_path / "tree.svg").read_text())


def test_render_with_a_status_snapshot_from_simulate(tmp_path):
    proc = run("simulate", str(trees.path("robot")), "--ticks", "1", "--json")
    snapshot = tmp_path / "snap.json"
    snapshot.write_text(proc.stdout.splitlines()[0])
    out = tmp_path / "robot.svg"
    proc = run("render", str(trees.path("robot")), "-o", str(out), "--status", str(snapshot))
    assert proc.returncode == 0, proc.stderr
    assert "#1f4fd8" in out.read_text()
    snapshot.write_text('{"nodes": {"Nobody": "SUCCESS"}}')
    proc = run("render", str(trees.path("robot")), "-o", str(out), "--status", str(snapshot))
    assert proc.returncode == 1 and "no node named 'Nobody'" in proc.stderr


def test_simulate_json_lines_follow_the_script_and_twins(tmp_path):
    script = tmp_path / "s.toml"
    script.write_text(
        '[initial]\nIsCommitted = "failure"\nCanReturn = "failure"\nCallHelp = "running"\n'
        '[[change]]\ntick = 3\nCanReturn = "success"\nReturnAndRecharge = "success"\n'
    )
    proc = run("simulate", str(trees.path("robot")), "--script", str(script), "--ticks", "3", "--json")
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(line) for line in proc.stdout.splitlines()]
    assert [line["tick"] for line in lines[:3]] == [1, 2, 3]
    first = lines[0]
    assert first["root"] == "RUNNING"
    assert first["nodes"]["CallHelp"] == "RUNNING"  # twins: one name, one status
    assert first["nodes"]["Keep-alive"] == "RUNNING" and "Task selection" not in first["nodes"]
    third = lines[2]
    assert third["root"] == "SUCCESS" and "CallHelp" not in third["nodes"]
    assert third["nodes"]["NegotiateTask"] == "SUCCESS"
    summary = lines[3]["summary"]
    assert summary["ticks"] == 3 and summary["node_ticks"] > 20 and summary["ticks_per_second"] > 0


def test_simulate_quiet_prints_only_the_summary_and_rich_prints_trees():
    proc = run(
        "simulate", str(DATA / "mission.xml"), "--script", str(DATA / "mission.toml"), "--ticks", "50", "--quiet"
    )
    assert proc.returncode == 0, proc.stderr
    (line,) = proc.stdout.splitlines()
    assert json.loads(line)["summary"]["ticks"] == 50
    result = runner.invoke(
        app, ["bt", "simulate", str(trees.path("robot")), "--ticks", "2", "--default-leaf", "running"]
    )
    assert result.exit_code == 0, result.output
    assert "tick 2: RUNNING" in result.output and "Perception" in result.output


def test_simulate_bad_script_is_a_clear_error(tmp_path):
    script = tmp_path / "s.toml"
    script.write_text('[initial]\nIsCommitted = "running"\n')
    proc = run("simulate", str(trees.path("robot")), "--script", str(script))
    assert proc.returncode == 1 and "'IsCommitted' is a Condition: it cannot be RUNNING" in proc.stderr
    script.write_text('[initial]\nWho = "success"\n')
    proc = run("simulate", str(trees.path("robot")), "--script", str(script))
    assert proc.returncode == 1 and "no Action or Condition named 'Who'" in proc.stderr
    script.write_text("[initial\n")
    proc = run("simulate", str(trees.path("robot")), "--script", str(script))
    assert proc.returncode == 1 and "bad TOML" in proc.stderr
