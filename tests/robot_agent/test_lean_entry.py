"""The robot's one command line (``robot_agent.options``): ``btfleet robot`` forwards to it, ``btfleet run``
starts robots through it, and it never imports typer."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fleet.run.procs import lean_robot as _lean_robot
from robot_agent.config import RobotConfig
from robot_agent.options import parse, parser
from tests.conftest import REPO, btfleet_cmd


def test_options_parse_with_config_defaults():
    args = parser({}).parse_args(
        ["--id", "r1", "--max-v", "0.3", "--connect", "tcp/a:1", "--connect", "tcp/b:2", "--log-json",
         "--stuck-after", "12", "--capabilities", "lift"]
    )  # fmt: skip
    assert args.id_ == "r1" and args.max_v == 0.3 and args.stuck_s == 12.0 and args.capabilities == "lift"
    assert args.connect == ["tcp/a:1", "tcp/b:2"] and args.log_json is True
    assert args.fleet == "default" and args.cid_arch == "default" and args.listen is None
    defaults = RobotConfig(fleet="f", id="r1")
    plain = parser({}).parse_args(["--id", "r1"])
    assert (plain.max_w, plain.radius, plain.queue_depth, plain.check_period, plain.retrain_epochs) == (
        defaults.max_w, defaults.radius, defaults.queue_depth, defaults.check_period_s, defaults.retrain_epochs
    )  # fmt: skip


def test_negative_coordinates_are_values_not_flags():
    args = parse(["--id", "r1", "--spawn", "-3.5,-2", "--battery-pct", "40"], {})
    assert args.spawn == "-3.5,-2" and args.battery_pct == 40.0


def test_environment_variables_give_defaults():
    args = parser({"BTFLEET_FLEET": "f9", "BTFLEET_LOG_LEVEL": "DEBUG"}).parse_args(["--id", "r1"])
    assert (args.fleet, args.log_level) == ("f9", "DEBUG")


def test_the_robot_entry_point_imports_no_typer_nor_openssl():
    code = (
        "import sys, robot_agent.__main__, robot_agent.options, robot_agent.entry, robot_agent.agent, "
        "robot_agent.planning; "
        "print(sorted(k for k in sys.modules if k.startswith(('typer', 'click', '_hashlib', 'fleet', 'starlette'))))"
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
@pytest.mark.parametrize("how", ["module", "btfleet"])
def test_bad_options_exit_2_naming_them(argv, says, how):
    cmd = [sys.executable, "-m", "robot_agent"] if how == "module" else btfleet_cmd("robot")
    out = subprocess.run([*cmd, *argv], capture_output=True, text=True, timeout=60, cwd=REPO)
    assert out.returncode == 2, out.stderr
    assert says in out.stderr
    assert "Traceback" not in out.stderr


def test_btfleet_robot_help_is_the_robots_own():
    out = subprocess.run(btfleet_cmd("robot", "--help"), capture_output=True, text=True, timeout=60, cwd=REPO)
    assert out.returncode == 0
    assert "usage: btfleet robot" in out.stdout and "--queue-depth" in out.stdout and "--fleet" in out.stdout


def test_btfleet_run_swaps_in_the_robot_entry_point_only_for_btfleet_robot():
    aliases = {"btfleet": [sys.executable, "-m", "cli"]}
    lean = _lean_robot(["btfleet", "robot", "--id", "{id}"], aliases)
    assert lean == [sys.executable, "-m", "robot_agent", "--id", "{id}"]
    assert _lean_robot(["python", "my_robot.py", "--id", "{id}"], aliases) == ["python", "my_robot.py", "--id", "{id}"]
