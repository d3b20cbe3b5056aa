"""The fleet view in a real browser, fed by a real world process, real robots' commands and a station's voice."""

from __future__ import annotations

import json
import math
import threading
import time

import pytest
from websockets.sync.client import connect

from protocol import keys
from protocol.messages import (
    AuctionAnnouncement,
    HelpCall,
    HelpReason,
    Point,
    Pose,
    TaskHeader,
    TaskProgress,
    TaskState,
    TaskStatus,
)
from protocol.transport import Node, TransportSettings
from tests.conftest import wait_for
from tests.fleet.dashboard.conftest import screenshot

pytestmark = pytest.mark.e2e


class Driver:
    """Sends each robot's (v, w) every 50 ms of wall time, as a robot's control loop would."""

    def __init__(self, clients, commands) -> None:
        self.clients, self.commands = clients, commands
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            for client, (v, w) in zip(self.clients, self.commands, strict=True):
                client.command(v, w)
            self._stop.wait(0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)


def _robot_xy(page, robot_id: str) -> tuple[float, float]:
    el = page.locator(f'#map [data-robot="{robot_id}"]')
    return float(el.get_attribute("data-x")), float(el.get_attribute("data-y"))


def test_robots_move_tasks_complete_help_shows(page, dashboard, start_world, robots, router_endpoint, fleet):
    start_world("--speed", "2", lockstep=False)
    r1, r2 = robots("r1"), robots("r2")
    assert r1.register(spawn=Pose(x=3.0, y=3.0, theta=0.0), max_acc=5.0).accepted
    assert r2.register(spawn=Pose(x=10.0, y=5.0, theta=1.57), max_acc=5.0).accepted
    url = dashboard("--rate", "15")
    driver = Driver([r1, r2], [(0.5, 0.0), (0.3, 0.4)])
    station = Node(TransportSettings(mode="client", connect=[router_endpoint]), fleet, "station", "s1")
    spy = Node(TransportSettings(mode="client", connect=[router_endpoint]), fleet, "client", "spy")
    spy.subscribe(spy.keys.any_speaker(keys.CMD_VEL))
    try:
        page.goto(url)
        # the map comes from the world's MAP queryable: 20 m x 10 m at 5 cm, a wall at x = 15
        page.wait_for_function("document.querySelector('#map').dataset.cells === '80000'")
        assert int(page.get_attribute("#map", "data-occupied")) > 1000
        assert page.locator('#map .station[data-station="s1"] .dock').count() == 1
        page.wait_for_selector('#map [data-robot="r1"]')
        page.wait_for_selector('#map [data-robot="r2"]')
        x0, y0 = _robot_xy(page, "r1")
        time.sleep(1.5)
        x1, y1 = _robot_xy(page, "r1")
        assert x1 - x0 > 0.5, f"r1 did not move on the map: {x0:.2f} -> {x1:.2f}"
        assert abs(y1 - y0) < 0.1
        r1.poll()
        assert abs(r1.latest.pose.x - x1) < 1.5, "the map lags the world by more than a few frames"
        r2.poll()
        heading = float(page.locator('#map [data-robot="r2"]').get_attribute("data-theta"))
        assert abs(math.remainder(heading - r2.latest.pose.theta, math.tau)) < 0.6, "r2's drawn heading must follow it"
        assert abs(math.remainder(heading - 1.57, math.tau)) > 0.3, "r2 turns: its heading is no longer its spawn's"

        # a task: announced (start and goal markers), assigned, underway, then completed with its dT and dB
        header = TaskHeader(id="s1-0001", auctioneer="s1", start=Point(x=4.0, y=2.0), goal=Point(x=12.0, y=8.0))
        station.publish(
            keys.ANNOUNCE,
            AuctionAnnouncement(auction_id="s1-0001", round=0, auctioneer="s1", task=header, deadline=1.0),
        )
        for state in (TaskState.ASSIGNED, TaskState.UNDERWAY):
            station.publish(
                keys.TASK_STATUS, TaskStatus(task_id="s1-0001", state=state, station="s1", robot="r1", t=1.0)
            )
        page.wait_for_selector('#tasks-table tr[data-task="s1-0001"][data-state="underway"]')
        page.wait_for_selector('#map .task[data-task="s1-0001"] .task-goal')
        assert page.inner_text('#robots-table tr[data-robot="r1"]').split("\t")[3] == "s1-0001"
        progress = TaskProgress(
            task_id="s1-0001",
            robot="r1",
            state=TaskState.COMPLETED,
            dT_pred_min=3.0,
            dB_pred_pct=4.5,
            dT_actual_min=3.4,
            dB_actual_pct=5.25,
            t=9.0,
        )
        r1.node.publish(keys.PROGRESS, progress, subject="s1")
        station.publish(
            keys.TASK_STATUS,
            TaskStatus(task_id="s1-0001", state=TaskState.COMPLETED, station="s1", robot="r1", progress=1.0, t=9.0),
        )
        page.wait_for_selector('#tasks-table tr[data-task="s1-0001"][data-state="completed"]')
        row = page.locator('#tasks-table tr[data-task="s1-0001"]')
        assert row.locator("td.dT").inner_text() == "3.00 / 3.40"
        assert row.locator("td.dB").inner_text() == "4.50 / 5.25"

        # a help call: highlighted on the map at the robot's position, flagged in both tables
        r2.node.publish(
            keys.HELP, HelpCall(robot="r2", pose=Pose(x=10.5, y=5.5), reason=HelpReason.BATTERY, text="low", t=9.5)
        )
        page.wait_for_selector('#map .help-marker[data-robot="r2"]')
        marker = page.locator('#map .help-marker[data-robot="r2"]')
        assert float(marker.get_attribute("cx")) == pytest.approx(10.5)
        page.wait_for_selector('#help-table tr.alert[data-robot="r2"]')
        assert "help" in page.inner_text('#robots-table tr[data-robot="r2"]')
        screenshot(page, "dashboard-fleet.png")

        # the time slider replays the recorded history: at its start r1 was near its spawn
        page.eval_on_selector("#slider", "s => { s.value = s.min; s.dispatchEvent(new Event('input')); }")
        page.wait_for_function("document.querySelector('#slider-t').textContent.includes('replay')")
        xr, _ = _robot_xy(page, "r1")
        assert xr < x0 + 0.3, f"replay at the start shows r1 at x={xr:.2f}, after it moved there"
        page.click("#live")
        wait_for(lambda: _robot_xy(page, "r1")[0] > x1, what="the live view again")
    finally:
        driver.close()
        station.close()

    # throttled: the world publishes each robot's state 40 times a second, the browser gets at most 15 frames
    with connect(url.replace("http", "ws") + "ws") as ws:
        frames, t0 = 0, time.monotonic()
        ws.send(json.dumps({"op": "publish", "topic": "cmd_vel", "robot": "r1", "v": 0.5, "w": 0.0}))
        while time.monotonic() - t0 < 2.0:
            try:
                ws.recv(timeout=0.2)
                frames += 1
            except TimeoutError:
                pass
    assert 2 <= frames <= 2.0 * 15 + 3, f"{frames} frames in 2 s"
    # no browser message became a velocity command: the only commanders are the robots themselves
    spy.inbox.wait(0.2)
    speakers = {env.parts.speaker for env in spy.inbox.drain()}
    spy.close()
    assert speakers <= {"r1", "r2"}, speakers
