"""The lean robot entry point parses ``btfleet robot``'s options, and ``btfleet run`` starts robots through it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from protocol.launch.run import _lean_robot
from robot_agent.__main__ import OPTIONS, options_of, parser_for
from robot_agent.cli import robot

REPO = Path(__file__).resolve().parents[2]


def test_options_come_from_the_typer_signature():
    args = parser_for(robot).parse_args(
        ["--id", "r1", "--max-v", "0.3", "--connect", "tcp/a:1", "--connect", "tcp/b:2", "--log-json",
         "--stuck-after", "12", "--capabilities", "lift"]
    )  # fmt: skip
    assert args.id_ == "r1" and args.max_v == 0.3 and args.stuck_s == 12.0 and args.capabilities == "lift"
    assert args.connect == ["tcp/a:1", "tcp/b:2"] and args.log_json is True
    assert args.fleet == "default" and args.cid_arch == "default" and args.listen is None


def test_the_stored_options_are_the_typer_signatures():
    assert json.loads(OPTIONS.read_text()) == options_of(robot), "run: python -m robot_agent --write-options"


def test_the_lean_entry_point_imports_no_typer_nor_openssl():
    code = (
        "import sys, robot_agent.__main__, robot_agent.entry, robot_agent.agent, robot_agent.planning; "
        "print(sorted(k for k in sys.modules if k.startswith(('typer', 'click', '_hashlib'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=REPO, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--id", "r1", "--max-v", "99"], "--max-v 99.0 is not in the range 0.01..10"),
        (["--id", "r1", "--stuck-after", "0.5"], "--stuck-after 0.5 is not at least 1"),
        (["--id", "r1", "--seed", "x"], "'x' is not a valid int"),
        (["--max-v", "0.3"], "--id"),
        (["--id", "bad id"], "invalid robot id"),
    ],
)
def test_bad_options_exit_2_naming_them(argv, says):
    out = subprocess.run([sys.executable, str(REPO / "robot_agent" / "__main__.py"), "robot", *argv],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert says in out.stderr


def test_btfleet_run_swaps_in_the_lean_entry_point_only_for_btfleet_robot():
    aliases = {"btfleet": [sys.executable, str(REPO / "cli.py")]}
    lean = _lean_robot(["btfleet", "robot", "--id", "{id}"], aliases)
    assert lean == [sys.executable, str(REPO / "robot_agent" / "__main__.py"), "robot", "--id", "{id}"]
    assert _lean_robot(["python", "my_robot.py", "--id", "{id}"], aliases) == ["python", "my_robot.py", "--id", "{id}"]
    assert _lean_robot(["btfleet", "robot"], {"btfleet": ["/usr/bin/btfleet"]}) == ["btfleet", "robot"]
