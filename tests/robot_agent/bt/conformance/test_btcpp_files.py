"""``btfleet bt validate`` on BehaviorTree.CPP 4.10's own example and test XML files (``data/btcpp``).

Every file loads except: those that use nodes BehaviorTree.CPP's C++ examples register (they fail only
for those IDs), and the fuzzing inputs that BehaviorTree.CPP refuses too (for the same reason).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from robot_agent.bt.xml_io import check, load
from tests.conftest import btfleet_cmd

BTCPP = Path(__file__).parent / "data" / "btcpp"
FILES = sorted(BTCPP.rglob("*.xml"))
#: Files that need nodes registered in C++ by BehaviorTree.CPP's examples, and those node IDs.
NEEDS_CPP_NODES = {
    "examples_test_files/Check.xml": {"CheckBattery", "CheckTemperature"},
    "examples_test_files/subtrees/Talk.xml": {"SaySomething", "SayHello"},
    # ... and uses its included trees CheckStatus and SayStuff as tags, which BehaviorTree.CPP refuses as
    # well ("Node not recognized: CheckStatus", with the C++ nodes registered)
    "examples_test_files/subtree_test.xml": {
        *("CheckBattery", "CheckTemperature", "SaySomething", "SayHello", "OpenGripper", "CloseGripper"),
        *("CheckStatus", "SayStuff"),
    },
}
#: Fuzzing inputs BehaviorTree.CPP refuses, with the reason both give.
REFUSED = {
    "fuzzing_corpus/corpus2.xml": "'Timeout' has no port 'timeout_ms'",
    "fuzzing_corpus/corpus3.xml": "'SetBlackboard' has no port 'key'",
    "fuzzing_corpus/corpus4.xml": "decorator 'ForceSuccess' must have exactly one child",
}


def test_the_files_are_there():
    assert len(FILES) == 18


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(BTCPP)))
def test_validate(path):
    rel = str(path.relative_to(BTCPP))
    problems = check(load(path, strict=False))
    if rel in NEEDS_CPP_NODES:
        unknown = {p.message.split("'")[1] for p in problems}
        assert problems and all("unknown node ID" in p.message for p in problems)
        assert unknown == NEEDS_CPP_NODES[rel]
    elif rel in REFUSED:
        assert any(REFUSED[rel] in p.message for p in problems), problems
    else:
        assert problems == []


def test_the_command_line_accepts_them_in_one_run():
    ok = [p for p in FILES if str(p.relative_to(BTCPP)) not in {**NEEDS_CPP_NODES, **REFUSED}]
    proc = subprocess.run(btfleet_cmd("bt", "validate", *map(str, ok)), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(": ok") == len(ok) == 12
