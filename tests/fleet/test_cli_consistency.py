"""One command line (issue 20): every command that joins a fleet takes the log options and exits with the same
status in one line when its router cannot be reached, creating nothing first; help texts say what they mean;
option names mean one thing each (old names still work, hidden)."""

from __future__ import annotations

import os
import subprocess

import pytest
from typer.testing import CliRunner

from cli import app
from protocol.transport import EXIT_CONFIG, EXIT_UNREACHABLE
from tests.conftest import REPO, btfleet_cmd, free_port

runner = CliRunner(env={"COLUMNS": "200", "TERM": "dumb"})


@pytest.mark.parametrize(
    "args",
    [
        ("tasks", "submit"),
        ("tasks", "list"),
        ("tasks", "show"),
        ("help", "list"),
        ("protocol", "spy"),
        ("world",),
        ("station",),
        ("dashboard",),
        ("router",),
    ],
    ids=" ".join,
)
def test_every_command_that_joins_a_fleet_takes_the_log_options(args):
    result = runner.invoke(app, [*args, "--help"])
    assert result.exit_code == 0, result.output
    assert "--log-level" in result.output and "--log-json" in result.output, result.output


def _start(args: tuple[str, ...], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        btfleet_cmd(*args), cwd=env["CWD"], env={**os.environ, **env}, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip


def test_without_a_router_clients_and_the_station_say_so_in_one_line_and_create_nothing(tmp_path):
    nowhere = f"tcp/127.0.0.1:{free_port()}"
    data = tmp_path / "data"
    env = {"BTFLEET_DATA_DIR": str(data), "CWD": str(tmp_path)}
    station = ("station", "--id", "s1", "--pose", "1,1", "--fleet", "f20")
    cases = {
        "station --db": (*station, "--db", str(tmp_path / "s1.db"), "--connect", nowhere),
        "station": (*station, "--connect", nowhere),
        "tasks submit": ("tasks", "submit", "--start", "1,1", "--goal", "2,2", "--connect", nowhere),
        "tasks list": ("tasks", "list", "--connect", nowhere, "--log-json"),
        "tasks show": ("tasks", "show", "s1-0001", "--connect", nowhere, "--log-level", "DEBUG"),
        "help list": ("help", "list", "--connect", nowhere),
    }
    procs = {name: _start(args, env) for name, args in cases.items()}  # side by side: the suite stays quick
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == EXIT_UNREACHABLE, f"{name}: {err[-2000:]}"
        lines = [line for line in err.splitlines() if line.strip() and " INFO " not in line and '"INFO"' not in line]
        assert len(lines) == 1 and "Traceback" not in err, f"{name}: {err[-2000:]}"
        assert lines[0].startswith(f"error: cannot open a Zenoh client session on {nowhere}"), f"{name}: {lines}"
    assert not (tmp_path / "s1.db").exists() and not data.exists(), "a station without its router created its database"
    assert not any(tmp_path.iterdir()), "nothing lands in the directory a command runs in"


def test_settings_a_restart_cannot_fix_exit_78_everywhere(tmp_path):
    env = {"BTFLEET_DATA_DIR": str(tmp_path / "data"), "CWD": str(tmp_path)}
    cases = {
        "world": ("world", "--mode", "broker"),
        "station": ("station", "--id", "s1", "--pose", "1,1", "--mode", "broker"),
        "robot": ("robot", "--id", "r1", "--mode", "broker"),
        "tasks list": ("tasks", "list", "--mode", "broker"),
        "spy": ("protocol", "spy", "--connect", "127.0.0.1:7447"),
    }
    procs = {name: _start(args, env) for name, args in cases.items()}
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == EXIT_CONFIG, f"{name}: {err[-2000:]}"
        assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), f"{name}: {err[-2000:]}"
    assert not any(tmp_path.iterdir())


def test_every_process_takes_the_lease_and_refuses_one_out_of_range(tmp_path):
    env = {"BTFLEET_DATA_DIR": str(tmp_path / "data"), "CWD": str(tmp_path)}
    cases = {
        "world": ("world",),
        "station": ("station", "--id", "s1", "--pose", "1,1"),
        "robot": ("robot", "--id", "r1"),
        "dashboard": ("dashboard", "--port", "0"),
    }
    procs = {name: _start((*args, "--lease-ms", "5"), env) for name, args in cases.items()}
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == EXIT_CONFIG, f"{name}: {err[-2000:]}"
        assert err.strip() == "error: lease 5 ms is out of range 100..600000", f"{name}: {err[-2000:]}"
    assert not any(tmp_path.iterdir())


def test_a_bad_log_level_is_a_usage_error_naming_the_option():
    for args in (("tasks", "list"), ("protocol", "spy"), ("router",)):
        result = runner.invoke(app, [*args, "--log-level", "LOUD"])
        assert result.exit_code == 2 and "--log-level" in result.output and "LOUD" in result.output, result.output


def test_help_texts_say_what_they_mean():
    station = runner.invoke(app, ["station", "--help"]).output
    assert "TOML file of [[task]] tables" in station, station
    assert "data directory" in station
    seed = runner.invoke(app, ["experiment", "paper", "--help"]).output
    assert "Random seed" in seed
    cid = runner.invoke(app, ["cid", "--help"]).output
    assert "inspect" not in cid and "train" in cid


def test_deploy_acl_writes_with_out_and_still_takes_output(tmp_path):
    fleet_file = REPO / "deploy" / "single-host.toml"
    for flag in ("--out", "-o", "--output"):
        target = tmp_path / f"router{flag.strip('-')}.json5"
        result = runner.invoke(app, ["deploy", "acl", str(fleet_file), flag, str(target)])
        assert result.exit_code == 0 and target.is_file(), result.output
    help_text = runner.invoke(app, ["deploy", "acl", "--help"]).output
    assert "--out" in help_text and "--output" not in help_text, "the old name is a hidden alias"
    missing = runner.invoke(app, ["deploy", "acl", str(fleet_file)])
    assert missing.exit_code == 2 and "--out" in missing.output


def test_a_task_file_takes_requires_like_the_option_and_still_loads_requirements(tmp_path):
    from station.scenario import load_tasks

    new, old = tmp_path / "new.toml", tmp_path / "old.toml"
    new.write_text('[[task]]\nstart = [1, 1]\ngoal = [2, 2]\nrequires = ["lift"]\n')
    old.write_text('[[task]]\nstart = [1, 1]\ngoal = [2, 2]\nrequirements = ["lift"]\n')
    assert load_tasks(new)[0].requirements == load_tasks(old)[0].requirements == ["lift"]


def test_a_scenario_takes_requires_like_the_option_and_names_a_nan():
    import math

    from fleet.run.scenario import ScenarioError, parse, with_overrides

    task = {"start": [5, 5], "goal": [40, 40]}
    new = parse({"task": [{**task, "requires": ["lift"]}]}, "s.toml")
    old = parse({"task": [{**task, "requirements": ["lift"]}]}, "s.toml")
    assert new.task[0].requirements == old.task[0].requirements == ["lift"]
    assert with_overrides(new, seed=3).task[0].requirements == ["lift"]
    refused = {
        "not both": {"task": [{**task, "requires": ["lift"], "requirements": ["lift"]}]},
        "task[0].goal[0]: NaN is not a coordinate": {"task": [{**task, "goal": [math.nan, 5]}]},
        "robot[0].start[0]: inf is not a coordinate": {"robot": [{"id": "r1", "start": [math.inf, 1]}]},
        "speed: -inf is not a number": {"clock": "free", "speed": -math.inf},
    }
    for text, doc in refused.items():
        with pytest.raises(ScenarioError, match=text.replace("[", r"\[").replace("]", r"\]")):
            parse(doc, "s.toml")
    with pytest.raises(ScenarioError, match="speed: inf is not a number"):
        with_overrides(new, speed=math.inf)


def test_tasks_submit_names_a_nan_or_an_infinity_wherever_it_is(tmp_path):
    env = {"CWD": str(tmp_path)}
    nowhere = f"tcp/127.0.0.1:{free_port()}"
    cases = {
        "--start nan,1: NaN is not a coordinate": ("--start", "nan,1", "--goal", "1,1"),
        "--goal 1,-inf: -inf is not a coordinate": ("--start", "1,1", "--goal", "1,-inf"),
        "NaN is not a number - at `$.release_time`": ("--start", "1,1", "--goal", "2,2", "--release", "nan"),
        "inf is not a coordinate - at `$.body[0].x`": ("--start", "1,1", "--goal", "2,2", "--subtasks", "goto:inf,1"),
    }
    procs = {text: _start(("tasks", "submit", *args, "--connect", nowhere), env) for text, args in cases.items()}
    for text, proc in procs.items():
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 1 and err == f"error: bad task: {text}\n", err
