"""BehaviorTree.CPP version 3 files: ``btfleet bt convert`` writes version 4, validate and simulate accept
version 3 with a warning, and the converted tree runs as the original means."""

from __future__ import annotations

import json
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

from robot_agent.bt import SUCCESS
from robot_agent.bt.builder import load_tree
from robot_agent.bt.xml_io import check, load, loads
from tests.conftest import btfleet_cmd

V3 = Path(__file__).parent / "data" / "v3_mission.xml"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(btfleet_cmd("bt", *args), capture_output=True, text=True, timeout=60)


def test_convert_applies_the_renames_of_bt_cpps_converter(tmp_path):
    out = tmp_path / "v4.xml"
    proc = run("convert", str(V3), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "version 3 file" in proc.stderr
    root = ET.fromstring(out.read_text())
    assert root.get("BTCPP_format") == "4" and root.get("main_tree_to_execute") == "Mission"
    steps = root.find("BehaviorTree[@ID='Mission']/SequenceWithMemory")
    assert steps is not None and steps.get("name") == "Steps"
    subtrees = steps.findall("SubTree")
    assert [s.get("ID") for s in subtrees] == ["GoTo", "Report"]
    assert subtrees[0].get("goal") == "{target}" and subtrees[1].get("_autoremap") == "true"
    assert steps.find("RetryUntilSuccessful") is not None
    assert "SubTreePlus" not in out.read_text() and "SequenceStar" not in out.read_text()
    assert check(load(out)) == [] and load(out).warnings == []


def test_validate_and_simulate_accept_version_3_with_a_warning():
    proc = run("validate", str(V3))
    assert proc.returncode == 0 and ": ok" in proc.stdout
    assert "warning:" in proc.stderr and "version 3" in proc.stderr
    proc = run("simulate", str(V3), "--ticks", "4", "--json")
    assert proc.returncode == 0, proc.stderr
    roots = [json.loads(line)["root"] for line in proc.stdout.splitlines()[:-1]]
    assert roots[-1] == "SUCCESS" and "warning:" in proc.stderr


def test_the_converted_tree_runs_with_version_3_meaning():
    tree = load_tree(str(V3))
    status = tree.tick()
    while status != SUCCESS:
        status = tree.tick()
    # the v3 SubTree remapped goal to target; the SubTreePlus with __autoremap saw target itself
    assert tree.blackboard.get("reported") == "dock"


def test_version_3_is_detected_without_a_format_attribute_when_it_uses_v3_constructs():
    doc = loads('<root><BehaviorTree ID="A"><SequenceStar><AlwaysSuccess/></SequenceStar></BehaviorTree></root>')
    assert doc.warnings and check(doc) == []
    assert loads('<root><BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree></root>').warnings == []


def test_convert_refuses_what_is_not_a_tree_file(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<root><BehaviorTree>")
    proc = run("convert", str(bad), "-o", str(tmp_path / "out.xml"))
    assert proc.returncode == 1 and "malformed XML" in proc.stderr and "Traceback" not in proc.stderr
    proc = run("convert", str(tmp_path / "missing.xml"), "-o", str(tmp_path / "out.xml"))
    assert proc.returncode == 1 and "no such file" in proc.stderr
