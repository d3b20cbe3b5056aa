"""Malformed, truncated and absurd files and options get a clear error naming what is wrong, never a traceback.

Across the commands that read files: ``btfleet world --map``, ``btfleet station`` (options and
``--tasks``), ``btfleet tasks submit``, ``btfleet up`` and ``btfleet bt validate``. Most run in-process
(typer's runner); the ones that need a fleet run as real processes against a real router.
"""

from __future__ import annotations

import struct
import subprocess
import zlib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app
from tests.conftest import btfleet_cmd, read_line_with

runner = CliRunner()

YAML = "image: {image}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
TOML_MAP = 'name = "m"\nbounds = [0, 0, 10, 10]\nresolution = 0.05\n'


def _png(width: int, height: int, idat: bytes) -> bytes:
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def _files(tmp: Path) -> dict[str, Path]:
    """Bad map files by case name."""
    files = {
        "zero.pgm": b"P5\n0 0\n255\n",
        "huge.pgm": b"P5\n20000 20000\n255\n" + bytes(1000),
        # A 20,000 x 20,000 PNG whose few hundred bytes inflate to 400 MB: refused from its header.
        "huge.png": _png(20000, 20000, zlib.compress(bytes(20001) * 16)),
        "zero.png": _png(0, 0, zlib.compress(b"")),
    }
    for name, data in files.items():
        (tmp / name).write_bytes(data)
    out = {}
    for name in files:
        out[name] = tmp / f"{name.replace('.', '_')}.yaml"
        out[name].write_text(YAML.format(image=name))
    texts = {
        "zero.toml": 'name = "z"\nbounds = [0, 0, 0, 0]\nresolution = 0.05\n',
        "huge.toml": 'name = "h"\nbounds = [0, 0, 1000, 1000]\nresolution = 0.05\n',
        "negdocks.toml": TOML_MAP + 'stations = [{ id = "s1", pose = [1, 1, 0], docks = -1 }]\n',
        "station_outside.toml": TOML_MAP + 'stations = [{ id = "s1", pose = [50, 50, 0], docks = 1 }]\n',
        "truncated.toml": TOML_MAP + 'stations = [{ id = "s1", pose = [1, 1, 0], do',
        "nan.toml": 'name = "n"\nbounds = [0, 0, 10, 10]\nresolution = nan\n',
        "negdt.toml": TOML_MAP + "[world]\ndt = -1\n",
        "truncated.yaml": "image: zero.pgm\nresolution: 0.05\norigin: [0, 0",
    }
    for name, text in texts.items():
        out[name] = tmp / name
        out[name].write_text(text)
    out["binary.toml"] = tmp / "binary.toml"
    out["binary.toml"].write_bytes(bytes(range(128, 256)) * 3)
    return out


MAP_CASES = {
    "zero.pgm": "bad PGM size 0x0",
    "huge.pgm": "20000x20000 pixels is too large",
    "huge.png": "20000x20000 pixels is too large",
    "zero.png": "bad PNG size 0x0",
    "zero.toml": "needs x1 > x0 and y1 > y0",
    "huge.toml": "grid of 20000x20000 cells is too large",
    "negdocks.toml": "docks must be a whole number 0..100, got -1",
    "station_outside.toml": "lies outside the map bounds",
    "truncated.toml": "not valid TOML",
    "nan.toml": "resolution: expected a number, got nan",
    "negdt.toml": "dt = -1: must be > 0",
    "truncated.yaml": "origin must be [x, y, yaw]",
    "binary.toml": "not UTF-8 text",
}


def _clear_error(result, text: str, code: int | None = None) -> None:
    out = result.output
    assert result.exit_code != 0, out
    if code is not None:
        assert result.exit_code == code, out
    assert text in out, out
    assert "Traceback" not in out
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)


@pytest.mark.parametrize("case", sorted(MAP_CASES))
def test_world_refuses_a_bad_map_file(tmp_path, case):
    path = _files(tmp_path)[case]
    _clear_error(runner.invoke(app, ["world", "--map", str(path), "--max-steps", "1"]), MAP_CASES[case], 2)


#: Absurd values of the world's options: each error names its option.
ABSURD_WORLD = (("--speed", "0"), ("--dt", "nan"), ("--obstacles", "-4"), ("--lockstep-timeout", "0"))


@pytest.mark.parametrize(
    ("args", "text"),
    [
        *(([option, value], option) for option, value in ABSURD_WORLD),
        (["--map", "/nonexistent/map.toml"], "cannot read map"),
        (["--map", "moon"], "unknown map 'moon'"),
    ],
)
def test_world_refuses_absurd_options(args, text):
    _clear_error(runner.invoke(app, ["world", *args]), text, 2)


STATION = ["station", "--id", "s1", "--bounds", "0,0,10,10", "--connect", "tcp/127.0.0.1:1"]


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--pose", "nan,1"], "--pose nan,1: NaN is not a coordinate"),
        (["--pose", "1e9,1"], "coordinates must lie within"),
        (["--pose", "a,b"], "is not X,Y[,THETA]"),
        (["--pose", "1,1", "--docks", "-1"], "--docks"),
        (["--pose", "1,1", "--bid-window", "-1"], "--bid-window -1: must be"),
        (["--pose", "1,1", "--bid-window", "nan"], "--bid-window nan: must be"),
        (["--pose", "1,1", "--award-retry", "inf"], "--award-retry inf: must be"),
        (["--pose", "1,1", "--max-parallel", "0"], "--max-parallel"),
        (["--pose", "1,1", "--award-attempts", "-3"], "--award-attempts"),
        (["--pose", "1,1", "--backoff-max", "0.1"], "shorter than --backoff-base"),
        (["--pose", "1,1", "--sync", "BOGUS"], "unknown sync mode"),
        (["--pose", "1,1", "--id", "s 1"], "invalid station id"),
    ],
)
def test_station_refuses_absurd_options(args, text):
    cmd = [*STATION, *args]
    if args[-2] == "--id":  # the later --id wins
        cmd = [*STATION[:1], *STATION[3:], *args]
    _clear_error(runner.invoke(app, cmd), text)


@pytest.mark.parametrize(
    ("content", "text"),
    [
        (b"[[task]]\nstart = [1, 1]\ngoal = [3", "cannot read task file"),
        (b"[[task]]\nstart = [1, 1]\ngoal = [nan, 5]\n", "task 0 goal: NaN is not a coordinate"),
        (b"[[task]]\nstart = [1, 1]\ngoal = [2, 2]\nrelease_time = inf\n", "task 0: inf is not a number"),
        (b"[[task]]\nstart = [1, 1]\ngoal = [2, 2]\nrequirements = ['lift']\nrequires = ['lift']\n", "not both"),
        (b"[[task]]\nstart = [1, 1]\ngoal = [2, 2]\npriority = -1\n", "task 0"),
        (bytes(range(128, 256)), "is not UTF-8 text"),
        (b"task = 3\n", "must be an array of tables"),
    ],
)
def test_station_refuses_a_bad_tasks_file(tmp_path, content, text):
    tasks = tmp_path / "tasks.toml"
    tasks.write_bytes(content)
    _clear_error(runner.invoke(app, [*STATION, "--pose", "1,1", "--tasks", str(tasks)]), text)


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--start", "nan,1", "--goal", "1,1"], "bad task"),
        (["--start", "1,1", "--goal", "1,1", "--priority", "-5"], "bad task"),
        (["--start", "1,1", "--goal", "1"], "--goal"),
        (["--start", "1,1", "--goal", "2,2", "--subtasks", "fly:1,2"], "fly"),
    ],
)
def test_tasks_submit_refuses_a_bad_task_before_connecting(args, text):
    _clear_error(runner.invoke(app, ["tasks", "submit", *args, "--connect", "tcp/127.0.0.1:1"]), text)


@pytest.mark.e2e
def test_a_task_outside_the_map_is_refused_by_file_and_by_submission(tmp_path, router_endpoint, fleet, spawn):
    outside = tmp_path / "outside.toml"
    outside.write_text("[[task]]\nstart = [1, 1]\ngoal = [500, 500]\n")
    base = ["--fleet", fleet, "--connect", router_endpoint, "--id", "s1", "--pose", "1,1", "--bounds", "0,0,10,10"]
    refused = subprocess.run(
        btfleet_cmd("station", *base, "--db", str(tmp_path / "a.db"), "--tasks", str(outside)),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert refused.returncode == 1 and "outside.toml task 0" in refused.stderr, refused.stderr
    assert "(500, 500) is outside the map (x 0..10, y 0..10)" in refused.stderr
    assert "Traceback" not in refused.stderr
    station = spawn(btfleet_cmd("station", *base, "--db", str(tmp_path / "b.db")))
    read_line_with(station, "station s1 ready", timeout=30)
    submit = subprocess.run(
        btfleet_cmd("tasks", "submit", "--fleet", fleet, "--connect", router_endpoint, "--start", "1,1",
                    "--goal", "-3,4", "--station", "s1", "--timeout", "5"),
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert submit.returncode == 1 and "refused the task" in submit.stderr and "outside the map" in submit.stderr
    assert "Traceback" not in submit.stderr


def _bad_trees(tmp: Path) -> dict[str, Path]:
    depth = 5000
    deep = "<Sequence>" * depth + "<AlwaysSuccess/>" + "</Sequence>" * depth
    lol = "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 9))
    texts = {
        "empty.xml": b"",
        "truncated.xml": b'<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><Al',
        "binary.xml": bytes(range(128, 256)),
        "deep.xml": f'<root BTCPP_format="4"><BehaviorTree ID="M">{deep}</BehaviorTree></root>'.encode(),
        "laughs.xml": (
            f'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY l0 "lolololololol">{lol}]>\n'
            '<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess name="&l8;"/></BehaviorTree></root>'
        ).encode(),
        "unknown.xml": b'<root BTCPP_format="4"><BehaviorTree ID="M"><Fly/></BehaviorTree></root>',
        "version.xml": b'<root BTCPP_format="2"><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>',
    }
    out = {}
    for name, data in texts.items():
        out[name] = tmp / name
        out[name].write_bytes(data)
    return out


TREE_CASES = {
    "empty.xml": "malformed XML: no element found",
    "truncated.xml": "malformed XML: unclosed token",
    "binary.xml": "is not UTF-8 text",
    "deep.xml": "elements nested deeper than 200 levels",
    "laughs.xml": "amplification",
    "unknown.xml": "Fly",
    "version.xml": "BTCPP_format '2' is not supported",
}


@pytest.mark.parametrize("case", sorted(TREE_CASES))
def test_bt_validate_refuses_a_bad_tree_file(tmp_path, case):
    path = _bad_trees(tmp_path)[case]
    result = runner.invoke(app, ["bt", "validate", str(path)])
    _clear_error(result, TREE_CASES[case], 1)
    assert f"{path}:" in result.output  # the file (and line) is named


FLEET = 'name = "x"\n[process.a]\ncommand = "btfleet router"\n'


@pytest.mark.parametrize(
    ("content", "text"),
    [
        (FLEET.encode()[:-12], "not valid TOML"),
        (bytes(range(128, 256)), "not UTF-8 text"),
        (b"stop_grace_s = inf\n" + FLEET.encode(), "stop_grace_s: Expected `float` <= 86400.0"),
        (b"stop_grace_s = -5\n" + FLEET.encode(), "stop_grace_s: Expected `float` > 0.0"),
        (FLEET.encode() + b"instances = 100000\n", "process.a.instances: Expected `int` <= 1000"),
        (FLEET.encode() + b"backoff_s = nan\n", "process.a.backoff_s"),
        (FLEET.encode() + b"after = ['a']\n", "cannot wait for itself"),
        (b'name = "bad name"\n[process.a]\ncommand = "btfleet router"\n', "not a valid fleet name"),
    ],
)
def test_up_refuses_a_bad_fleet_file(tmp_path, content, text):
    fleet_file = tmp_path / "fleet.toml"
    fleet_file.write_bytes(content)
    result = runner.invoke(app, ["up", str(fleet_file), "--run-dir", str(tmp_path / "run")])
    _clear_error(result, text, 2)
    assert not (tmp_path / "run" / "supervisor.pid").exists()
