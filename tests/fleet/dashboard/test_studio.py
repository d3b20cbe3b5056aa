"""The BT studio in a real browser: edit, save as BehaviorTree.CPP XML that `btfleet bt validate` accepts,
export, and the seed's debug mode (ticking, double-click on a leaf, twins, discarded changes)."""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from fleet.dashboard.studio.model import document_to_json
from robot_agent import trees
from robot_agent.bt.errors import BTError
from robot_agent.bt.simulate import Script, Simulator
from robot_agent.bt.xml_io import load, loads
from tests.conftest import REPO, btfleet_cmd, wait_for
from tests.fleet.dashboard.conftest import screenshot

pytestmark = pytest.mark.e2e
DATA = Path(__file__).parent / "data"
BT_DATA = REPO / "tests" / "robot_agent" / "bt" / "data"
CANVAS = "#studio-canvas"


def node(page, name: str, nth: int = 0):
    return page.locator(f'{CANVAS} g.bt-node[data-name="{name}"]').nth(nth)


def count(page) -> int:
    return page.locator(f"{CANVAS} g.bt-node").count()


def open_in_studio(page, url: str, path: Path) -> None:
    page.goto(url)
    page.click("button[data-tab=studio]")
    page.set_input_files("#open-file", str(path))
    page.wait_for_selector(f'{CANVAS} g.bt-node[data-name="Root"]')


def download(page, keys: str, dest: Path) -> str:
    with page.expect_download() as info:
        page.keyboard.press(keys)
    info.value.save_as(dest)
    return dest.read_text(encoding="utf-8")


def test_edit_save_validate_export(page, dashboard, tmp_path):
    open_in_studio(page, dashboard(), trees.path("robot"))
    n0 = count(page)
    # add a new Action under the selected "Execute" sequence
    node(page, "Execute").click()
    page.fill("#new-leaf-name", "LogDone")
    page.click('button[data-new-leaf="Action"]')
    assert count(page) == n0 + 1
    page.focus(CANVAS)
    page.keyboard.press("Control+z")
    assert count(page) == n0 and node(page, "LogDone").count() == 0
    page.keyboard.press("Control+y")
    assert node(page, "LogDone").count() == 1
    # copy, paste, delete
    node(page, "CommitmentChanged").click()
    page.keyboard.press("Control+c")
    page.keyboard.press("Control+v")
    assert page.locator(f'{CANVAS} g.bt-node[data-name="CommitmentChanged"]').count() == 2
    page.keyboard.press("Delete")
    assert page.locator(f'{CANVAS} g.bt-node[data-name="CommitmentChanged"]').count() == 1
    # a detached Condition, then linked under "Get a task" with L
    page.keyboard.press("Escape")
    page.fill("#new-leaf-name", "Checked")
    page.click('button[data-new-leaf="Condition"]')
    assert "detached" in node(page, "Checked").get_attribute("class")
    node(page, "Get a task").click()
    node(page, "Checked").click(modifiers=["Shift"])
    page.keyboard.press("l")
    assert "detached" not in node(page, "Checked").get_attribute("class")
    # the two IsNotCommitted leaves become twins
    node(page, "IsNotCommitted", 0).click()
    node(page, "IsNotCommitted", 1).click(modifiers=["Shift"])
    page.keyboard.press("t")
    assert node(page, "IsNotCommitted", 1).get_attribute("data-twin") == "IsNotCommitted"
    # import the GoTo subtree from another file under "Execute" and give it its mandatory port
    node(page, "Execute").click()
    page.set_input_files("#import-file", str(BT_DATA / "lib" / "moves.xml"))
    page.wait_for_selector(f'{CANVAS} g.bt-node[data-kind="SubTree"]')
    page.fill("#prop-port-goal", "{target}")
    page.press("#prop-port-goal", "Tab")
    page.keyboard.press("a")  # auto-arrange
    page.focus(CANVAS)
    saved = tmp_path / "tree.xml"
    xml = download(page, "Control+s", saved)
    result = subprocess.run(btfleet_cmd("bt", "validate", str(saved)), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "ok" in result.stdout
    root = ET.fromstring(xml)
    execute = root.find(".//ReactiveSequence[@name='Execute']")
    assert [c.tag for c in execute] == ["ExecuteTask", "NotifyFinish", "LogDone", "SubTree"]
    assert execute[3].get("ID") == "GoTo" and execute[3].get("goal") == "{target}"
    assert "Checked" in [c.tag for c in root.find(".//ReactiveSequence[@name='Get a task']")]
    assert [e.get("_twin") for e in root.iter("IsNotCommitted")] == ["IsNotCommitted", "IsNotCommitted"]
    assert root.find("BehaviorTree[@ID='GoTo']") is not None
    assert root.find("TreeNodesModel/Action[@ID='LogDone']") is not None
    assert root.find("TreeNodesModel/Condition[@ID='Checked']") is not None
    assert page.get_attribute("#problems", "data-count") == "0"
    svg = download(page, "Control+e", tmp_path / "tree.svg")
    assert svg.startswith("<svg") and "LogDone" in svg
    tex = download(page, "Control+Shift+E", tmp_path / "tree.tex")
    assert r"\begin{tikzpicture}" in tex and "LogDone" in tex


def test_debug_mode_double_click(page, dashboard):
    open_in_studio(page, dashboard(), trees.path("robot"))
    page.focus(CANVAS)
    page.keyboard.press("F6")  # one tick: every leaf succeeds by default
    assert page.get_attribute(CANVAS, "data-root") == "success"
    assert node(page, "IsCommitted").get_attribute("data-status") == "success"
    assert node(page, "Not committed").get_attribute("data-status") == "idle"
    # double-click a reached Condition: it fails, and the next tick takes the other branch
    node(page, "IsCommitted").dblclick()
    page.keyboard.press("F6")
    assert node(page, "IsCommitted").get_attribute("data-status") == "failure"
    assert node(page, "Committed").get_attribute("data-status") == "failure"
    assert node(page, "Not committed").get_attribute("data-status") == "success"
    fill = node(page, "IsCommitted").locator(".status-box").get_attribute("fill")
    assert fill == "#d62828"
    # twins follow: double-clicking one CallHelp changes all three
    node(page, "CallHelp", 0).dblclick()
    values = page.eval_on_selector_all(f'{CANVAS} g[data-name="CallHelp"]', "els => els.map(e => e.dataset.value)")
    assert values == ["failure"] * 3
    # ... but no tick reaches them: at the next tick the change is discarded
    page.keyboard.press("F6")
    values = page.eval_on_selector_all(f'{CANVAS} g[data-name="CallHelp"]', "els => els.map(e => e.dataset.value)")
    assert values == ["success"] * 3
    assert all(
        s == "idle"
        for s in page.eval_on_selector_all(f'{CANVAS} g[data-name="CallHelp"]', "els => els.map(e => e.dataset.status)")
    )
    # a failing Perception makes the Emergency branch call for help: every twin shows the reached status
    node(page, "Perception").dblclick()
    page.keyboard.press("F6")
    statuses = page.eval_on_selector_all(f'{CANVAS} g[data-name="CallHelp"]', "els => els.map(e => e.dataset.status)")
    assert statuses == ["success"] * 3
    # F5 ticks at the chosen interval until F5 again
    page.fill("#tick-interval", "50")
    page.press("#tick-interval", "Tab")
    page.focus(CANVAS)
    before = int(page.get_attribute(CANVAS, "data-ticks"))
    page.keyboard.press("F5")
    page.wait_for_function(f"Number(document.querySelector('{CANVAS}').dataset.ticks) >= {before + 5}")

    # while it ticks the canvas is redrawn every 50 ms: double-click where the nodes are, as a person would
    def dblclick(name: str) -> None:
        box = wait_for(lambda: node(page, name).bounding_box(), what=f"{name} on the canvas")
        page.mouse.dblclick(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.wait_for_timeout(120)

    dblclick("NegotiateTask")  # it fails, so the tick goes on to the Execute branch
    page.wait_for_selector(f'{CANVAS} g[data-name="ExecuteTask"][data-status="success"]')
    dblclick("ExecuteTask")
    dblclick("ExecuteTask")  # success -> failure -> running
    page.wait_for_selector(f'{CANVAS} g[data-name="ExecuteTask"][data-status="running"]')
    screenshot(page, "studio-debug.png")
    page.keyboard.press("F5")
    stopped = int(page.get_attribute(CANVAS, "data-ticks"))
    page.wait_for_timeout(300)
    assert int(page.get_attribute(CANVAS, "data-ticks")) == stopped


@pytest.mark.parametrize(
    ("tree", "script", "ticks"),
    [
        (DATA / "every_node.xml", DATA / "every_node.toml", 12),
        (DATA / "bt_cpp_nodes.xml", DATA / "bt_cpp_nodes.toml", 14),
        (BT_DATA / "mission.xml", BT_DATA / "mission.toml", 6),
    ],
    ids=["every-node", "bt-cpp-nodes", "mission"],
)
def test_browser_ticks_match_the_runtime(page, dashboard, tree, script, ticks):
    """The studio's JavaScript interpreter and btfleet's runtime give the same statuses, node by node."""
    doc = load(tree)
    sim = Simulator(doc, Script.load(script), interval_ms=100)
    expected = []
    for report in sim.run(ticks):
        expected.append({"root": report.root, "nodes": {str(k): v for k, v in sorted(sim.tree.snapshot().items())}})
    s = Script.load(script)
    js_script = {"default": s.default, "initial": s.initial, "changes": {str(k): v for k, v in s.changes.items()}}
    page.goto(dashboard())
    got = page.evaluate(
        "([doc, script, ticks]) => window.btfleet.simulateDocument(doc, script, ticks, 100)"
        ".map(r => ({root: r.root, nodes: r.nodes}))",
        [document_to_json(doc), js_script, ticks],
    )
    assert len(sim.tree.nodes) > 10
    for tick, (want, have) in enumerate(zip(expected, got, strict=True), 1):
        assert have == want, f"tick {tick}"


def test_browser_ticks_match_the_runtime_on_random_trees(page, dashboard):
    """100 random trees of the built-ins (the differential test's generator: scripts, pre/post conditions,
    interruptible nodes), leaves scripted per tick: the same snapshot in the browser and in btfleet."""
    import random

    from tests.robot_agent.bt.differential.generate import random_case

    cases = []
    for seed in range(100):
        case = random_case(seed)
        xml = case.xml.replace("</root>", '<TreeNodesModel><Action ID="Leaf"/></TreeNodesModel></root>')
        rng = random.Random(seed)
        statuses = ("success", "failure", "running")
        changes = [
            {"tick": t, **{n: rng.choice(statuses) for n in case.scripts if rng.random() < 0.4}} for t in range(1, 9)
        ]
        data = {"initial": {n: s[0].lower() for n, s in case.scripts.items()}, "change": changes}
        doc = loads(xml)
        sim = Simulator(doc, Script.from_dict(data), interval_ms=100)
        sim.tree.blackboard.set("x", 0)
        try:
            expected = [{"root": r.root, "nodes": {str(k): v for k, v in sorted(sim.tree.snapshot().items())}}
                        for r in sim.run(8)]  # fmt: skip
        except BTError:
            continue  # BehaviorTree.CPP throws there too (a skipped condition of WhileDoElse...)
        script = Script.from_dict(data)
        js = {
            "default": script.default,
            "initial": script.initial,
            "changes": {str(k): v for k, v in script.changes.items()},
        }
        cases.append((seed, document_to_json(doc), js, expected))
    page.goto(dashboard())
    got = page.evaluate(
        "(cases) => cases.map(([seed, doc, script]) => window.btfleet.simulateDocument(doc, script, 8, 100, {x: 0})"
        ".map(r => ({root: r.root, nodes: r.nodes})))",
        [c[:3] for c in cases],
    )
    assert len(cases) >= 95
    for (seed, _, _, expected), have in zip(cases, got, strict=True):
        assert have == expected, f"seed {seed}"
