"""``btfleet run`` checks its inputs before it starts anything (issue 20): the map, the layout on it, the counts,
the dashboard's port and the results directory are refused in one line, with no process started and no
directory left; a start that fails all the same leaves a directory a rerun replaces."""

from __future__ import annotations

import json
import socket
import sys
from pathlib import Path

import pytest

from fleet.run import preflight, results, scenario, world_map
from fleet.run.scenario import ScenarioError
from tests.fleet.launch.runhelpers import processes_mentioning, run_btfleet
from world_server.maps import BUILTIN, load_map


def _refused(result, out: Path) -> str:
    """The one line a refused run printed; nothing was started or created."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stdout + result.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "CRASH" not in result.stdout + result.stderr and "Traceback" not in result.stderr
    assert not out.exists()  # no results directory: a rerun is never blocked by it
    assert processes_mentioning(str(out)) == []
    return lines[0]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--stations", "0"], "error: --stations 0: a run needs at least one station"),
        (["--robots", "0"], "error: --robots 0: a run needs at least one robot"),
        (["--map", "{bad_map}"], "error: --map: "),
        (["--map", "{tmp}/nowhere.yaml"], "error: --map: no map file "),
        (["{wall_task}"], "task[0].start: (24, 8) is blocked or unreachable"),
        (["--dashboard", "--dashboard-port", "{busy}"], "is in use"),
        (["--dashboard-port", "70000", "--dashboard"], "error: --dashboard-port 70000: not a TCP port"),
        (["--dashboard-linger", "3"], "error: --dashboard-linger: only with --dashboard"),
    ],
    ids=["stations-0", "robots-0", "bad-map", "no-map-file", "task-in-a-wall", "busy-port", "port-range", "linger"],
)
def test_bad_inputs_are_refused_before_anything_starts(tmp_path: Path, args: list[str], expected: str):
    bad_map = tmp_path / "bad.yaml"
    bad_map.write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    wall_task = tmp_path / "wall.toml"  # (24, 8) is inside one of the paper map's blocks
    wall_task.write_text("[[task]]\nstart = [24, 8]\ngoal = [40, 40]\n")
    out = tmp_path / "results"
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        values = {"bad_map": str(bad_map), "tmp": str(tmp_path), "wall_task": str(wall_task), "busy": str(port)}
        argv = [a.format(**values) for a in args]
        line = _refused(run_btfleet(*argv, "--results", str(out), cwd=tmp_path, timeout=60), out)
    assert expected in line
    assert "--map: --map" not in line
    if "busy" in args[-1]:
        assert line.startswith(f"error: --dashboard-port {port}: 127.0.0.1:{port} is in use")
    if args[0] == "--map" and args[1] == "{bad_map}":
        assert "missing.pgm" in line  # the map's own problem, named


def test_a_failed_start_leaves_a_directory_the_rerun_replaces(tmp_path: Path):
    """The world's command fails (here: a stand-in that says why and exits 2): the run ends with that as its
    last line, no CRASH block; the directory holds the logs and ``failed-start.txt``, and the same command
    again replaces it."""
    cmd = [sys.executable, "-c", "import sys; print('error: the world cannot start here'); sys.exit(2)"]
    scen = tmp_path / "s.toml"
    scen.write_text(f"robots = 1\n[commands]\nworld = {json.dumps(cmd)}\n")
    out = tmp_path / "results"
    outputs = []
    for _ in range(2):
        result = run_btfleet(str(scen), "--results", str(out), cwd=tmp_path, timeout=120)
        outputs.append(result)
        assert result.returncode == 2, result.stdout + result.stderr
        last = result.stderr.strip().splitlines()[-1]
        assert last == (
            "error: world failed to start: exited with status 2: error: the world cannot start here "
            f"(logs in {out}/logs/)"
        ), result.stderr
        assert "CRASH" not in result.stdout + result.stderr and "Traceback" not in result.stderr
        assert (out / results.FAILED_START).is_file() and (out / "logs" / "world.log").is_file()
    assert "not empty" not in outputs[1].stderr
    assert f"--results {out}: replaced the logs of the run that failed to start there" in outputs[1].stdout
    assert processes_mentioning(str(out)) == []


def test_a_directory_with_results_is_still_refused(tmp_path: Path):
    out = tmp_path / "done"
    out.mkdir()
    (out / "summary.json").write_text("{}\n")
    with pytest.raises(ScenarioError, match="the directory is not empty"):
        preflight.results_dir(out)
    assert (out / "summary.json").is_file()
    assert preflight.results_dir(tmp_path / "new") is None


@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_every_built_in_map_name_runs_as_btfleet_world_takes_it(tmp_path: Path, name: str):
    """``run --map warehouse`` resolves as ``world --map warehouse`` does, lays out on it, and the world file
    over it (for drawn stations) loads with them."""
    sc = scenario.with_overrides(scenario.load(None), map=name, stations=4)
    assert sc.map == name
    lay = preflight.layout(sc, "--map")
    assert len(lay.stations) == 4 and len(lay.robots) == 3 and len(lay.tasks) == 6
    drawn = lay.extra_stations()
    assert drawn  # no built-in map has four stations of its own
    wmap = load_map(world_map.world_file(tmp_path / "world.toml", sc.map, sc.name, lay))
    assert {s.id for s in lay.stations} <= {s.id for s in wmap.stations}


def test_a_missing_map_file_names_the_option_once():
    with pytest.raises(ScenarioError) as err:
        scenario.with_overrides(scenario.load(None), map="nowhere.yaml")
    assert str(err.value).startswith("--map: no map file /")


def test_counts_below_one_in_a_file_are_refused_naming_the_field(tmp_path: Path):
    f = tmp_path / "s.toml"
    f.write_text("robots = 0\n")
    with pytest.raises(ScenarioError, match=r"s\.toml: robots: 0: a run needs at least one robot"):
        scenario.load(f)


def _store(path: Path, rows: int, trained: bool) -> None:
    from robot_agent.cid.store import CIDStore, Row

    store = CIDStore(path)
    for i in range(rows):
        store.add(Row(xI=i * 3.0, yI=1, xF=40, yF=40 - i * 3.0, np=2, d=50, B=90, V=0.5, dT=2.5, dB=1.0))
    if trained:
        store.save_weights("default", b"\0" * 16, rows_used=rows)
    store.close()


def test_cid_from_a_run_without_retraining_says_so_and_leaves_the_stores_as_they_were(tmp_path: Path):
    earlier = tmp_path / "earlier"
    (earlier / "cid").mkdir(parents=True)
    _store(earlier / "cid" / "r1.db", 5, trained=False)
    _store(earlier / "cid" / "r2.db", 3, trained=False)
    before = {p.name: p.read_bytes() for p in (earlier / "cid").iterdir()}
    note = preflight.cid_note(earlier, ["r1", "r2", "r3"])
    assert note is not None and note.startswith(f"CID: no robot in {earlier} has a retrained network")
    assert "r1 5, r2 3" in note and note.endswith(f"starting from {earlier}'s stores")
    assert {p.name: p.read_bytes() for p in (earlier / "cid").iterdir()} == before  # read from copies
    assert "every robot starts empty" in (preflight.cid_note(earlier, ["r7"]) or "")
    _store(earlier / "cid" / "r2.db", 0, trained=True)
    assert preflight.cid_note(earlier, ["r1", "r2"]) is None  # r2 brings a retrained network: nothing to say


def test_summary_table_shows_dashes_for_missing_figures_and_a_rate_that_divides():
    from fleet.run.summary import sim_over_wall

    s = {
        "tasks": {"completed": 1, "total": 2, "failed": 0, "lost": 1, "transferred": 0},
        "help_calls": 0,
        "makespan_s": 40.0,
        "distance_m": {"total": 12.0},
        "collisions": {"wall": 0},
        "messages": {"total": 10},
        "sim_time_s": 331.4,
        "run_wall_s": 8.6,
        "wall_s": 11.3,
        "sim_over_wall": sim_over_wall(331.4, 8.6),
        "lockstep": True,
        "robots": {"r1": {"tasks_completed": 1, "distance_m": 12.0}},  # interrupted: no world metrics
        "robot_peak_rss_mb": {"r1": None},
    }
    table = results.table(s)
    assert "nan" not in table
    row = next(line for line in table.splitlines() if line.startswith("r1"))
    assert row.split()[-2:] == ["-", "-"]
    assert "331.4 s simulated in 8.6 s wall after every robot registered (38.5x, lockstep); 11.3 s wall in all" in table
