"""The robot view in a real browser: a robot's live tree with the running branch in the dissertation's green."""

from __future__ import annotations

import pytest

from robot_agent.bt import RUNNING
from tests.fleet.dashboard.peers import TreeRobot

pytestmark = pytest.mark.e2e
GREEN, BLUE, RED = "#1a9a3a", "#1f4fd8", "#d62828"


def _status_box_fill(page, name: str) -> str | None:
    return page.eval_on_selector(
        f'#robot-tree [data-name="{name}"]', "g => g.querySelector('.status-box')?.getAttribute('fill') ?? null"
    )


def test_running_branch_is_green(page, dashboard, router_endpoint, fleet):
    url = dashboard()
    robot = TreeRobot(
        router_endpoint,
        fleet,
        "r1",
        {"IsNotCommitted": False, "ExecuteTask": RUNNING, "CanContinue": True, "IsCommitted": True},
    )
    try:
        page.goto(url)
        page.click("button[data-tab=robot]")
        page.wait_for_selector('#robot-tree [data-name="ExecuteTask"][data-status="running"]', timeout=15_000)
        assert robot.queries >= 1, "the dashboard never asked the robot for its tree"
        running = page.eval_on_selector_all(
            '#robot-tree .bt-node[data-status="running"]', "els => els.map(e => e.dataset.name)"
        )
        # the running branch from the root down to the running action, and nothing else
        assert set(running) == {"Root", "Task selection", "Execute", "ExecuteTask"}
        for name in running:
            assert _status_box_fill(page, name) == GREEN, name
        node_id = page.get_attribute('#robot-tree [data-name="ExecuteTask"]', "data-node-id")
        assert page.get_attribute(f'#robot-tree line[data-link-to="{node_id}"]', "stroke") == GREEN
        # reached and finished: blue success, red failure; not reached: no box, black link
        assert _status_box_fill(page, "Perception") == BLUE
        assert page.get_attribute('#robot-tree [data-name="Get a task"]', "data-status") == "failure"
        assert _status_box_fill(page, "Get a task") == RED
        assert page.get_attribute('#robot-tree [data-name="NotifyFinish"]', "data-status") == "idle"
        assert _status_box_fill(page, "NotifyFinish") is None
        idle_id = page.get_attribute('#robot-tree [data-name="NotifyFinish"]', "data-node-id")
        assert page.get_attribute(f'#robot-tree line[data-link-to="{idle_id}"]', "stroke") == "#000000"
        # the three CallHelp leaves are twins in robot.xml: two dashed twin links join them
        assert page.locator("#robot-tree .twin-link").count() == 2
        # this robot publishes no BtBlackboard: the view says so (test_robot_live.py shows a real one)
        assert page.inner_text("#robot-blackboard-note") == "no blackboard heard from r1 yet"
        assert page.locator("#robot-blackboard tbody tr").count() == 0
        # the tree follows the robot: its action finishes and the next one runs
        robot.leaves["ExecuteTask"] = 2
        robot.leaves["NotifyFinish"] = RUNNING
        page.wait_for_selector('#robot-tree [data-name="NotifyFinish"][data-status="running"]')
        assert page.get_attribute('#robot-tree [data-name="ExecuteTask"]', "data-status") == "success"
    finally:
        robot.close()
