"""The generated built-in maps (warehouse, office): ROS map_server files, loading, planning, a real world on them."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys

import numpy as np
import pytest

from robot_agent.planning.planner import Planner
from tests.conftest import REPO, btfleet_cmd
from world_server import mapgen
from world_server.grid import to_occupancy_grid
from world_server.images import read_image
from world_server.maps import BUILTIN, load_map, parse_simple_yaml

#: Points a robot must reach besides the docks: inside aisles and bays, inside rooms (through their doors).
INSIDE = {
    "warehouse": [(15.0, 5.25), (30.0, 19.25), (18.0, 26.5), (23.0, 15.0), (37.5, 2.0)],
    "office": [(7.3, 5.0), (12.3, 15.0), (17.3, 5.0), (27.3, 15.0), (22.3, 2.0)],
}


@pytest.mark.parametrize("name", ["warehouse", "office"])
def test_written_files_are_map_server_files_that_load_as_the_built_in(name, tmp_path):
    files = mapgen.write(mapgen.generate(name), tmp_path)
    assert sorted(p.name for p in files) == sorted(f"{name}.{ext}" for ext in ("yaml", "pgm", "toml"))
    meta = parse_simple_yaml((tmp_path / f"{name}.yaml").read_text(), name)
    assert meta["image"] == f"{name}.pgm" and meta["mode"] == "trinary" and meta["resolution"] == 0.05
    assert (tmp_path / f"{name}.pgm").read_bytes()[:2] == b"P5"
    pixels = read_image(tmp_path / f"{name}.pgm")
    assert set(np.unique(pixels).tolist()) == {mapgen.OCCUPIED_SHADE, mapgen.FREE_SHADE}
    built_in = load_map(name)
    bare = load_map(tmp_path / f"{name}.yaml")
    scenario = load_map(tmp_path / f"{name}.toml")
    assert np.array_equal(built_in.grid, bare.grid) and np.array_equal(built_in.grid, scenario.grid)
    assert bare.stations == [] and len(built_in.stations) >= 2
    assert [(s.id, s.pose, s.docks) for s in scenario.stations] == [(s.id, s.pose, s.docks) for s in built_in.stations]
    assert [z.rect for z in scenario.zones] == [z.rect for z in built_in.zones]
    assert scenario.spawns == built_in.spawns
    # The same name always gives the same bytes.
    again = tmp_path / "again"
    mapgen.write(mapgen.generate(name), again)
    assert (again / f"{name}.pgm").read_bytes() == (tmp_path / f"{name}.pgm").read_bytes()


@pytest.mark.parametrize("name", ["warehouse", "office"])
def test_a_robot_can_plan_between_every_dock_and_into_every_bay(name):
    wmap = load_map(name)
    planner = Planner.from_occupancy_grid(to_occupancy_grid(wmap), robot_radius=0.3, margin=0.1)
    points = [d for s in wmap.stations for d in s.docks] + [p[:2] for p in wmap.spawns] + INSIDE[name]
    for a, b in itertools.permutations(points, 2):
        plan = planner.plan(a, b)
        assert plan is not None, f"{name}: no path from {a} to {b}"
        assert plan.grid_length >= math.dist(a, b) - 0.1


def test_office_rooms_are_entered_by_their_doors_and_warehouse_aisles_are_walled():
    office = load_map("office")
    planner = Planner.from_occupancy_grid(to_occupancy_grid(office), robot_radius=0.3, margin=0.1)
    # Straight below the corridor point is the room's wall; the door is off to the side, so the path turns.
    plan = planner.plan((7.3, 10.0), (7.3, 5.0))
    assert plan is not None and plan.grid_length > 5.0 + 0.3
    cell = office.grid[round(8.4 / office.resolution), round(7.3 / office.resolution)]
    assert cell == 100, "the room's corridor wall is occupied"
    warehouse = load_map("warehouse")
    rack = warehouse.grid[round(3.5 / warehouse.resolution), round(15.0 / warehouse.resolution)]
    aisle = warehouse.grid[round(5.25 / warehouse.resolution), round(15.0 / warehouse.resolution)]
    assert (rack, aisle) == (100, 0)


def test_map_commands_list_and_generate_and_refuse_bad_input(tmp_path):
    def btfleet(*args):
        return subprocess.run(btfleet_cmd("map", *args), cwd=REPO, capture_output=True, text=True, timeout=60)

    listed = btfleet("list")
    assert listed.returncode == 0 and [line.split()[0] for line in listed.stdout.splitlines()] == list(BUILTIN)
    made = btfleet("generate", "office", "--out", str(tmp_path / "maps"))
    assert made.returncode == 0, made.stderr
    assert [p.rsplit("/", 1)[-1] for p in made.stdout.split()] == ["office.yaml", "office.pgm", "office.toml"]
    for args, text in [
        (("generate", "office", "--out", str(tmp_path / "maps")), "already has office.yaml"),
        (("generate", "lab", "--out", str(tmp_path)), "no generated map 'lab'"),
        (("generate", "office", "--out", str(tmp_path / "maps" / "office.yaml")), "is not a directory"),
    ]:
        bad = btfleet(*args)
        assert bad.returncode == 2 and "Traceback" not in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1 and text in bad.stderr, bad.stderr
    assert btfleet("generate", "office", "--out", str(tmp_path / "maps"), "--force").returncode == 0


@pytest.mark.parametrize("name", ["warehouse", "office"])
def test_btfleet_world_serves_a_built_in_map_by_name(name, start_world, robots):
    start_world("--seed", "3", map_=name, lockstep=False)
    client = robots("r1")
    grid = client.get_map()
    wmap = load_map(name)
    assert (grid.info.width, grid.info.height) == (wmap.grid.shape[1], wmap.grid.shape[0])
    assert [s.id for s in grid.stations] == [s.id for s in wmap.stations]
    reply = client.register()
    assert reply.accepted, reply
    docks = [d for s in wmap.stations for d in s.docks] + [p[:2] for p in wmap.spawns]
    assert min(math.dist((reply.spawn.x, reply.spawn.y), d) for d in docks) < 0.05


def test_load_map_names_every_built_in_in_its_error():
    with pytest.raises(Exception, match="paper, warehouse, office"):
        load_map("nowhere")
    assert sys.modules["world_server.mapgen"].GENERATORS.keys() <= BUILTIN.keys()


@pytest.mark.e2e
def test_btfleet_run_completes_tasks_on_the_generated_office_files(tmp_path):
    """Robots plan and drive through the office's doors in a real run, on the files ``map generate`` wrote."""
    import json
    import os

    mapgen.write(mapgen.generate("office"), tmp_path / "maps")
    out = tmp_path / "results"
    result = subprocess.run(
        btfleet_cmd("run", "--map", str(tmp_path / "maps" / "office.toml"), "--robots", "3", "--tasks-per-robot",
                    "2", "--results", str(out), "--sim-time-limit", "1500", "--progress", "plain"),
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks"]["completed"] == summary["tasks"]["total"] == 6
    layout = json.loads((out / "layout.json").read_text())
    assert [s["id"] for s in layout["stations"]] == ["s1", "s2"] and all(s["in_map"] for s in layout["stations"])
