"""The dashboard at 1000x700 in a real browser: tables that fit, labels inside the map and clear of what they
name, tasks in their holder's colour, no stale paths, tab URLs, and what the page says while it connects.

Fed by a real world process (``paper``), test robots registered with it, and a station's and the robots' own
messages over a real router, as in ``test_fleet_view``.
"""

from __future__ import annotations

import pytest

from protocol import keys
from protocol.messages import (
    AuctionAnnouncement,
    PlannedPath,
    Point,
    Pose,
    RobotInfo,
    TaskHeader,
    TaskProgress,
    TaskState,
    TaskStatus,
)
from protocol.transport import Node, TransportSettings
from tests.conftest import wait_for
from tests.fleet.dashboard.conftest import screenshot

pytestmark = pytest.mark.e2e

#: fleet.js's colour of r1 and of a task nobody holds.
R1, UNHELD = "#4e79a7", "#8a94a6"


@pytest.fixture
def small(browser):
    context = browser.new_context(viewport={"width": 1000, "height": 700})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.set_default_timeout(60_000)
    yield pg
    context.close()
    assert errors == [], f"JavaScript errors on the page: {errors}"


def _task(station: Node, robot_nodes: dict, tid: str, start, goal, state: TaskState, robot: str | None) -> None:
    header = TaskHeader(id=tid, auctioneer="s1", start=Point(x=start[0], y=start[1]), goal=Point(x=goal[0], y=goal[1]))
    announcement = AuctionAnnouncement(auction_id=tid, round=0, auctioneer="s1", task=header, deadline=1)
    station.publish(keys.ANNOUNCE, announcement)
    if robot is not None:
        station.publish(keys.TASK_STATUS, TaskStatus(task_id=tid, state=state, station="s1", robot=robot, t=2.0))
        progress = TaskProgress(task_id=tid, robot=robot, state=state, dT_pred_min=2.5, dB_pred_pct=3.0,
                                dT_actual_min=2.75 if state == TaskState.COMPLETED else 0.0, t=2.0)  # fmt: skip
        robot_nodes[robot].node.publish(keys.PROGRESS, progress, subject="s1")


def _fleet(start_world, robots, router_endpoint, fleet):
    """r1 at the map's right edge, r2 docked at s1 (its label near the docks), r3 idle; and s1's voice."""
    start_world(map_="paper", lockstep=False)
    clients = {"r1": robots("r1"), "r2": robots("r2"), "r3": robots("r3")}
    spawns = {"r1": (49.3, 25.0), "r2": (4.5, 5.0), "r3": (20.0, 45.0)}
    for rid, (x, y) in spawns.items():
        assert clients[rid].register(spawn=Pose(x=x, y=y, theta=0.0)).accepted
    station = Node(TransportSettings(mode="client", connect=[router_endpoint]), fleet, "station", "s1")
    return clients, station


def _tell(clients: dict, station: Node) -> None:
    """What the robots and the station say (again, until the page shows it): r1 holds an underway task, r2
    finished one, nobody holds the third; r1 and the idle r3 each sent a plan."""
    for rid, c in clients.items():
        c.node.publish(keys.ROBOT_INFO, RobotInfo(robot=rid, cid_rows=12345, cid_trained_at=1234.5, t=1.0))
    _task(station, clients, "s1-0001", (40.0, 20.0), (49.0, 28.0), TaskState.UNDERWAY, "r1")
    _task(station, clients, "s1-0002", (6.0, 6.0), (10.0, 12.0), TaskState.COMPLETED, "r2")
    _task(station, clients, "s1-0003", (30.0, 40.0), (35.0, 44.0), TaskState.QUEUED, None)
    for rid, pts in (("r1", [49.3, 25.0, 45.0, 22.0, 40.0, 20.0]), ("r3", [20.0, 45.0, 30.0, 45.0])):
        clients[rid].node.publish(keys.PATH, PlannedPath(robot=rid, seq=1, t=1.0, points=pts))


def _shown(page, clients, station, selector: str) -> None:
    def told():
        _tell(clients, station)
        return page.locator(selector).count() > 0

    wait_for(told, timeout=60, interval=0.5, what=selector)


_GEOMETRY = """() => {
  const map = document.querySelector('#map');
  const vb = map.viewBox.baseVal;
  const rect = el => { const r = el.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; };
  const labels = [...map.querySelectorAll('.layer-labels text')].map(t => {
    const b = t.getBBox();
    return { key: t.dataset.label, inside: b.x >= vb.x - 1e-6 && b.y >= vb.y - 1e-6 &&
             b.x + b.width <= vb.x + vb.width + 1e-6 && b.y + b.height <= vb.y + vb.height + 1e-6, box: rect(t) };
  });
  const tables = [...document.querySelectorAll('.tables table.grid')].map(t =>
    ({ id: t.id, width: t.scrollWidth, room: t.closest('.tables').clientWidth }));
  return { labels, tables, page: [document.documentElement.scrollWidth, window.innerWidth],
           docks: [...map.querySelectorAll('.dock')].map(rect),
           bodies: [...map.querySelectorAll('.layer-robots .body')].map(rect) };
}"""


def _overlap(a, b) -> float:
    return max(0.0, min(a[2], b[2]) - max(a[0], b[0])) * max(0.0, min(a[3], b[3]) - max(a[1], b[1]))


def test_at_1000x700_tables_fit_and_labels_stay_inside_and_clear(small, dashboard, start_world, robots,
                                                                 router_endpoint, fleet):  # fmt: skip
    page = small
    clients, station = _fleet(start_world, robots, router_endpoint, fleet)
    try:
        page.goto(dashboard())
        for selector in (
            '#tasks-table tr[data-task="s1-0003"]',
            '#tasks-table tr[data-task="s1-0002"][data-state="completed"]',
            '#map .path[data-robot="r1"]',
            '#map .layer-labels text[data-label="robot:r1"]',
        ):
            _shown(page, clients, station, selector)
        page.wait_for_function("document.querySelector('#robots-table').innerText.includes('12345')")
        geo = page.evaluate(_GEOMETRY)
        screenshot(page, "dashboard-1000x700.png")
        wider = []
        for width in (1180, 1200, 1280, 1400):  # both sides of the switch to two columns
            page.set_viewport_size({"width": width, "height": 800})
            page.wait_for_timeout(300)
            wider += [(width, t) for t in page.evaluate(_GEOMETRY)["tables"]]
    finally:
        station.close()
    assert geo["page"][0] <= geo["page"][1], "the page scrolls sideways"
    for width, t in [(1000, t) for t in geo["tables"]] + wider:
        assert t["width"] <= t["room"], f"at {width} px {t['id']} is {t['width']} px wide in {t['room']} px"
    keys_ = {label["key"] for label in geo["labels"]}
    assert {"station:s1", "robot:r1", "robot:r2", "robot:r3", "task:s1-0001", "task:s1-0003"} <= keys_
    assert all(label["inside"] for label in geo["labels"]), [lb["key"] for lb in geo["labels"] if not lb["inside"]]
    for label in geo["labels"]:
        for dock in geo["docks"]:
            assert _overlap(label["box"], dock) < 1.0, f"{label['key']} covers a dock"
        if label["key"].startswith(("task:", "station:")):
            for body in geo["bodies"]:
                assert _overlap(label["box"], body) < 1.0, f"{label['key']} is under a robot"
    # tasks in their holder's colour, grey while nobody holds one
    assert page.get_attribute('#map .task[data-task="s1-0001"]', "data-colour") == R1
    assert page.get_attribute('#map .task[data-task="s1-0003"]', "data-colour") == UNHELD
    # only a robot with a task draws its plan: r3 is idle, its old plan is not shown
    assert page.locator('#map .path[data-robot="r3"]').count() == 0
    # a running task has no actual dT or dB yet; a finished one has both
    assert page.inner_text('#tasks-table tr[data-task="s1-0001"] td.dT') == "2.50 / –"
    assert page.inner_text('#tasks-table tr[data-task="s1-0002"] td.dT') == "2.50 / 2.75"


def test_tabs_have_urls_of_their_own(small, dashboard, start_world, robots, router_endpoint, fleet):
    page = small
    clients, station = _fleet(start_world, robots, router_endpoint, fleet)
    url = dashboard()
    try:
        page.goto(url)
        _shown(page, clients, station, '#robots-table tr[data-robot="r2"]')
        assert page.evaluate("location.hash") == "#/fleet"
        page.click("button[data-tab=robot]")
        page.wait_for_function("location.hash.startsWith('#/robot/')")
        page.select_option("#robot-select", "r2")
        page.wait_for_function("location.hash === '#/robot/r2'")
        page.click("button[data-tab=studio]")
        page.wait_for_function("location.hash === '#/studio'")
        page.go_back()  # the robot tab again, on r2
        page.wait_for_function("location.hash === '#/robot/r2'")
        assert page.locator("#tab-robot.active").count() == 1
        # a link opens its tab: a fresh page on #/robot/r3 shows r3's robot view, #/studio the studio
        other = page.context.new_page()
        other.goto(url + "#/robot/r3")
        other.wait_for_selector("#tab-robot.active")
        wait_for(lambda: other.evaluate("document.querySelector('#robot-select').value") == "r3", timeout=30)
        other.goto(url + "#/studio")
        other.wait_for_selector("#tab-studio.active")
        assert other.locator("button.tab.active").inner_text() == "BT studio"
        other.close()
    finally:
        station.close()


def test_the_page_says_what_it_waits_for(small, dashboard, spawn, router_endpoint, fleet, start_world):
    page = small
    url = dashboard()
    page.goto(url)
    # a fleet with no world yet: connected, and the page says it has not heard a world (not a blank map)
    page.wait_for_function("document.querySelector('#status-note').textContent.includes('no world heard')")
    assert page.get_attribute("#conn", "class") == "conn on"
    start_world(map_="paper", lockstep=False)
    page.wait_for_function("document.querySelector('#status-note').hidden")
    assert page.locator("#map .grid-image").count() == 1
    html = page.evaluate("fetch('/').then(r => r.text())")
    assert "Connecting to the dashboard server" in html, "before the script runs, the page says it connects"
