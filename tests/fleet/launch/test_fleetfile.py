"""Fleet files: a good one expands as documented; a bad one is a clear error naming the field, and starts nothing."""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import pytest

from fleet.launch import FleetFileError, load, parse
from fleet.launch.fleetfile import only
from tests.conftest import REPO
from tests.fleet.launch.conftest import btfleet, write_fleet

DEPLOY = REPO / "deploy"


def plan_of(text: str, tmp_path: Path, env: dict[str, str] | None = None):
    return load(write_fleet(tmp_path / "f.toml", text), env=env or {}, cwd=tmp_path)


def test_good_file_expands_instances_placeholders_aliases_and_stages(tmp_path):
    plan = plan_of(
        """
name = "demo"
connect = ["tcp/127.0.0.1:7501"]
[env]
SHARED = "1"
[process.router]
command = "btfleet router --listen tcp/127.0.0.1:7501"
ready = { line = "router ready" }
[process.robot]
instances = ["r1", "r2"]
command = ["python", "-c", "print('{instance} of {fleet}')"]
env = { ME = "{name}" }
after = ["router"]
alive = "robot/{instance}"
restart = "on-failure"
[process.watcher]
instances = 2
command = "python -c pass"
after = ["robot@r2"]
""",
        tmp_path,
    )
    names = [p.name for p in plan.processes]
    assert names == ["router", "robot@r1", "robot@r2", "watcher@1", "watcher@2"]
    router, r1, r2, w1, _ = plan.processes
    assert router.argv[:3] == [sys.executable, "-m", "cli"] and router.argv[3:5] == ["router", "--listen"]
    assert r1.argv == [sys.executable, "-c", "print('r1 of demo')"]
    assert r1.env["ME"] == "robot@r1" and r1.env["SHARED"] == "1" and r1.env["BTFLEET_FLEET"] == "demo"
    assert r1.env["BTFLEET_CONNECT"] == "tcp/127.0.0.1:7501"
    assert r2.alive == "robot/r2" and r2.group == "robot" and r2.restart == "on-failure"
    assert (router.stage, r1.stage, w1.stage) == (0, 1, 2)
    assert w1.after == ["robot@r2"] and r1.after == ["router"]
    assert plan.run_dir == str(tmp_path / "runs" / "demo")
    assert r1.log == str(tmp_path / "runs" / "demo" / "logs" / "robot@r1.log")
    assert [p.name for p in only(plan, ["watcher@1"]).processes] == ["router", "robot@r2", "watcher@1"]


def test_environment_interpolation_with_defaults(tmp_path):
    text = 'name = "${FLEET:-demo}"\n[process.a]\ncommand = "python -c \'print(1)\' ${PORT:-7447} $$HOME"\n'
    assert plan_of(text, tmp_path).processes[0].argv[-2:] == ["7447", "$HOME"]
    plan = plan_of(text, tmp_path, env={"FLEET": "other", "PORT": "9000"})
    assert plan.name == "other" and plan.processes[0].argv[-2] == "9000"


#: name -> (the text of a bad fleet file, what its error must say)
BAD = {
    case["name"]: (case["file"], case["error"])
    for case in tomllib.loads((Path(__file__).parent / "bad_fleet_files.toml").read_text())["case"]
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_file_is_a_clear_error_naming_the_field(tmp_path, case):
    text, expected = BAD[case]
    with pytest.raises(FleetFileError) as err:
        plan_of(text, tmp_path)
    assert expected in str(err.value)
    assert str(err.value).startswith(str(tmp_path / "f.toml"))


def test_bad_file_on_the_command_line_starts_nothing(tmp_path):
    path = write_fleet(
        tmp_path / "bad.toml",
        'name = "f"\n[process.good]\ncommand = "python -m tests.fleet.launch.procs.stubborn"\n'
        '[process.bad]\ncommand = "python"\nrestart = "sometimes"\n',
    )
    result = btfleet("up", str(path), cwd=tmp_path)
    assert result.returncode == 2
    assert "process.bad.restart: Invalid enum value 'sometimes'" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "runs").exists(), "a bad file must start nothing (not even a run directory)"
    missing = btfleet("up", str(tmp_path / "nope.toml"), cwd=tmp_path)
    assert missing.returncode == 2 and "cannot read the fleet file" in missing.stderr


@pytest.mark.parametrize("name", ["single-host.toml", "two-host-a.toml", "two-host-b.toml"])
def test_deploy_fleet_files_are_valid(name, tmp_path):
    plan = load(DEPLOY / name, env={}, cwd=tmp_path)
    names = {p.name for p in plan.processes}
    assert "router" in names and plan.processes[0].name == "router"
    assert all(p.stage > 0 for p in plan.processes if p.name != "router"), "everything waits for the router"
    assert all(p.restart == "on-failure" for p in plan.processes)


def test_two_host_files_split_the_fleet_and_connect_router_b_to_a(tmp_path):
    a = load(DEPLOY / "two-host-a.toml", env={"BTFLEET_HOST_A": "10.0.0.5"}, cwd=tmp_path)
    b = load(DEPLOY / "two-host-b.toml", env={"BTFLEET_HOST_A": "10.0.0.5"}, cwd=tmp_path)
    assert {p.group for p in a.processes} == {"router", "world", "stations"}
    assert {p.group for p in b.processes} == {"router", "robots"}
    router_b = b.processes[0].argv
    assert router_b[router_b.index("--connect") + 1] == "tcp/10.0.0.5:7447"
    assert a.run_dir != b.run_dir and a.name == b.name
    assert a.connect == ["tcp/127.0.0.1:7447"] and b.connect == ["tcp/127.0.0.1:7448"]


def test_parse_accepts_a_dict_for_programmatic_use(tmp_path):
    plan = parse({"name": "x", "process": {"a": {"command": ["python", "-V"]}}}, cwd=tmp_path, env={})
    assert plan.processes[0].argv == [sys.executable, "-V"]
