"""Real robot processes on the dashboard: each robot's planned path on the map in its colour, and its
blackboard, live, in the robot view (a real world, real ``btfleet robot`` processes, a scripted station)."""

from __future__ import annotations

import json
import math

import pytest

from protocol import keys
from protocol.messages import PlannedPath
from tests.fleet.dashboard.conftest import screenshot
from tests.robot_agent.conftest import HALL, start_robot, station  # noqa: F401 (fixtures)

pytestmark = pytest.mark.e2e
#: robotColour() in fleet.js: r1 and r2 take the palette's first two colours.
COLOURS = {"r1": "#4e79a7", "r2": "#f28e2b"}
GOALS = {"r1": (20.0, 4.0), "r2": (4.0, 6.5)}


def _polyline(page, robot: str) -> list[tuple[float, float]]:
    """The robot's path on the map, back in map metres (the SVG's y runs down from the map's top)."""
    top = page.evaluate("window.btfleet.fleet.bounds.top")
    text = page.get_attribute(f'#map .path[data-robot="{robot}"] polyline', "points")
    return [(float(x), top - float(y)) for x, y in (p.split(",") for p in text.split())]


def test_paths_on_the_map_and_blackboard_in_the_robot_view(
    page,
    dashboard,
    start_world,
    start_robot,  # noqa: F811
    station,  # noqa: F811
    make_node,
):
    start_world("--speed", "1", map_=HALL, lockstep=False)
    url = dashboard()
    spy = make_node("client", "spy")
    spy.subscribe(spy.keys.any_speaker(keys.PATH))
    start_robot("r1", "--spawn", "4,4,0")
    start_robot("r2", "--spawn", "20,6,3.14159")
    s = station()
    starts = {"r1": (4.0, 4.0), "r2": (20.0, 6.0)}
    tasks = {rid: s.task(starts[rid], GOALS[rid]) for rid in GOALS}
    for rid, task in tasks.items():
        s.wait_bid(s.announce(task), rid)
        assert s.award(task, rid).accept
    page.goto(url)
    # each robot's path to its goal, as the robot planned it, in the robot's colour
    for rid, goal in GOALS.items():
        page.wait_for_selector(f'#map .path[data-robot="{rid}"][data-goal="{goal[0]:g},{goal[1]:g}"]', timeout=30_000)
    sent: dict[str, list[PlannedPath]] = {"r1": [], "r2": []}
    for env in spy.inbox.drain():
        sent[env.msg.robot].append(env.msg)
    for rid, goal in GOALS.items():
        line = _polyline(page, rid)
        assert len(line) >= 3, f"{rid}'s path should go around the block: {line}"
        assert math.dist(line[-1], goal) < 0.3
        # exactly a path the robot sent (the map may show a later replan than the first)
        flat = [round(c, 2) for xy in line for c in xy]
        assert any(p.points == flat for p in sent[rid]), (flat, [p.points for p in sent[rid]])
        assert page.get_attribute(f'#map .path[data-robot="{rid}"] polyline', "stroke") == COLOURS[rid]
        assert page.get_attribute(f'#map .robot[data-robot="{rid}"] .body', "style") == f"fill: {COLOURS[rid]}"
    assert int(page.get_attribute("#map", "data-paths")) == 2
    screenshot(page, "dashboard-paths.png")
    # the robot view: r1's blackboard, key by key, following the robot
    page.click('#robots-table tr[data-robot="r1"]')
    page.click("button[data-tab=robot]")
    row = '#robot-blackboard tr[data-key="{}"] td.val'
    page.wait_for_selector(row.format("battery"))
    page.wait_for_function(f"document.querySelector('{row.format('task')}')?.textContent === '{tasks['r1'].header.id}'")
    # the task's end or start, or (on a slow machine the robot may be done by now) the goal of a plan it sent
    page.wait_for_function(f"document.querySelector('{row.format('goal')}')?.textContent.startsWith('[')")
    goal = json.loads(page.inner_text(row.format("goal")))
    sent["r1"] += [env.msg for env in spy.inbox.drain() if env.msg.robot == "r1"]
    goals = [(20.0, 4.0), (4.0, 4.0), *((p.goal.x, p.goal.y) for p in sent["r1"] if p.goal is not None)]
    assert any(math.dist(goal, g) < 0.01 for g in goals), (goal, goals)
    assert float(page.inner_text(row.format("battery"))) <= 100.0
    assert float(page.inner_text(row.format("CanContinue.FB"))) > 0  # the CID's predicted final battery
    assert page.get_attribute("#robot-blackboard", "data-robot") == "r1"
    pose = page.inner_text(row.format("pose"))
    page.wait_for_function(f"document.querySelector('{row.format('pose')}').textContent !== '{pose}'")
    page.wait_for_selector('#robot-tree [data-name="ExecuteTask"][data-status="running"]')
    screenshot(page, "dashboard-robot.png")
