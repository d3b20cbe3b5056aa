"""Scenario files: defaults, overrides, and bad files refused with the field named before anything starts."""

from __future__ import annotations

from pathlib import Path

import pytest

from fleet.run import scenario
from fleet.run.scenario import ScenarioError
from tests.fleet.launch.runhelpers import processes_mentioning, run_btfleet


def test_bare_scenario_is_the_seed_experiment_in_small():
    sc = scenario.load(None)
    assert (sc.map, sc.robots, sc.stations, sc.tasks_per_robot, sc.clock) == ("paper", 3, 2, 2, "lockstep")


def test_tables_without_counts_are_the_whole_lists(tmp_path: Path):
    f = tmp_path / "s.toml"
    f.write_text(
        '[[robot]]\nid = "a"\n[[robot]]\nid = "b"\nmax_v = 0.3\ncapabilities = ["lift"]\n'
        "[[task]]\nstart = [5, 5]\ngoal = [40, 40]\nrelease_s = 3\n"
        '[[task]]\nstart = [5, 6]\ngoal = [40, 41]\nsubtasks = [{ kind = "go_to", x = 5, y = 6 }, { kind = "pick" }]\n'
    )
    sc = scenario.load(f)
    assert sc.robots == 2 and sc.tasks_per_robot == 0 and len(sc.task) == 2
    assert sc.robot[1].capabilities == ["lift"] and sc.task[1].subtasks[1].__class__.__name__ == "Pick"
    more = scenario.with_overrides(sc, robots=5, tasks_per_robot=1, seed=4)
    assert (more.robots, more.tasks_per_robot, more.task, more.seed) == (5, 1, [], 4)


BAD = [
    ('robots = "three"', "robots: Expected `int`, got `str`"),
    ('[[robot]]\nid = "r1"\nmax_v = 99', "robot[0].max_v: Expected `float` <= 10.0"),
    ('[[robot]]\nid = "r1"\nspeed = 1', "robot[0].speed: is not a known field"),
    ("[[task]]\nstart = [1, 2]", "task[0].goal: is required"),
    ('[[task]]\nstart = [1, 2]\ngoal = [3, 4]\nsubtasks = [{ kind = "fly" }]', "task[0].subtasks[0].kind"),
    ('map = "nowhere.yaml"', "map: no map file"),
    ('map = "maze"', "map: 'maze' is neither a built-in map"),
    ('clock = "fast"', "clock: Invalid enum value 'fast' (use lockstep or free)"),
    ('[[station]]\nid = "s9"\npose = [1]', "station[0].pose: Expected `array` of length >= 2"),
    ('[[robot]]\nid = "r1"\n[[robot]]\nid = "r1"', "robot: duplicate id(s) r1"),
    (
        '[[station]]\nid = "s1"\npose = [1, 1]\n[[task]]\nstart = [1, 2]\ngoal = [3, 4]\nstation = "s7"',
        "task[0].station",
    ),
    ("seed = -1", "seed: Expected `int` >= 0"),
    ("robots = 3\nrobots = 4", "not valid TOML"),
]


@pytest.mark.parametrize(("text", "expected"), BAD, ids=[b[1].split(":")[0] for b in BAD])
def test_bad_scenarios_name_the_field(tmp_path: Path, text: str, expected: str):
    f = tmp_path / "bad.toml"
    f.write_text(text + "\n")
    with pytest.raises(ScenarioError) as err:
        scenario.load(f)
    assert str(err.value).startswith(f"{f}: ") and expected in str(err.value)


def test_bad_override_names_the_option():
    with pytest.raises(ScenarioError, match="cid_arch: Invalid enum value 'huge'"):
        scenario.with_overrides(scenario.load(None), cid_arch="huge")
    with pytest.raises(ScenarioError, match=r"--map: 'x\.png' is neither"):
        scenario.with_overrides(scenario.load(None), map="x.png")


def test_btfleet_run_refuses_a_bad_file_and_starts_nothing(tmp_path: Path):
    f = tmp_path / "bad.toml"
    f.write_text('[[robot]]\nid = "r1"\nbattery = { health = 2 }\n')
    out = tmp_path / "results"
    result = run_btfleet(str(f), "--results", str(out), cwd=tmp_path, timeout=30)
    assert result.returncode == 2
    assert "robot[0].battery.health: Expected `float` <= 1" in result.stderr
    assert not out.exists()  # no results directory, no logs: no process was started
    assert processes_mentioning(str(out)) == []


def test_btfleet_run_refuses_contradicting_options(tmp_path: Path):
    result = run_btfleet("--lockstep", "--speed", "10", "--results", str(tmp_path / "r"), cwd=tmp_path, timeout=30)
    assert result.returncode == 2 and "--lockstep or --speed" in result.stderr
