"""Live traffic of a real ``btfleet run`` validates against the committed JSON Schemas (``jsonschema``).

A tiny lockstep run (2 robots on ``paper``, one task nobody can do, so CANNOT bids with an infinite value
go out) runs as OS processes; ``btfleet protocol spy`` records everything published in the run's fleet as
JSON lines, and the test asks every queryable of the live world, stations and a robot itself (the requests
and answers of queries are not published, so the spy cannot see them). Each message is checked with
jsonschema's own validator for the dialect each schema declares, against ``protocol/schemas/*.json``.

Types a short run does not emit (``SYNTHETIC``: a help call, a transfer and its acknowledgement, and the
world's ``ErrorReply`` to a request it cannot decode) get a synthetic trigger: the test sends them (or the
malformed request) through the same router, and they are recorded the same way.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import jsonschema
import pytest

from protocol import MESSAGES, keys
from protocol.codec import decode, encode, to_jsonable
from protocol.messages import (
    BtTreeRequest,
    ErrorReply,
    HelpCall,
    HelpQuery,
    MapRequest,
    Point,
    Pose,
    RobotRegistration,
    TaskQuery,
    TaskSubmission,
    TaskTransfer,
    TransferAck,
)
from protocol.schema import DIALECT, SCHEMA_DIR
from protocol.transport import Node, TransportSettings
from tests.conftest import REPO, btfleet_cmd, wait_for
from tests.strategies import cannot_bid, minimal

pytestmark = pytest.mark.e2e

SCENARIO = """
name = "contract"
seed = 4
robots = 2
task = [
  { start = [8, 6], goal = [12, 10] },
  { start = [44, 42], goal = [40, 38] },
  { start = [9, 12], goal = [14, 4], requirements = ["warp_drive"] },  # nobody has it: CANNOT bids
]
"""

#: Messages checked per type (every Bid is: the CANNOT ones are the point).
PER_TYPE = 200
#: Published only by a robot that is stuck or cannot continue, or answered only to a malformed request.
SYNTHETIC = {"HelpCall", "TaskTransfer", "TransferAck", "ErrorReply"}


def _validators() -> dict[str, jsonschema.protocols.Validator]:
    out = {}
    for path in sorted(SCHEMA_DIR.glob("*.json")):
        schema = json.loads(path.read_text())
        assert schema.get("$schema") == DIALECT, f"{path.name} does not declare its dialect"
        cls = jsonschema.validators.validator_for(schema)
        cls.check_schema(schema)
        out[path.stem] = cls(schema)
    return out


def _layout(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):  # not written yet, or half written
        return None


def _spy(fleet: str, endpoint: str, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        btfleet_cmd("protocol", "spy", "--fleet", fleet, "--connect", endpoint),
        cwd=REPO,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        stdout=out.open("w"),
        stderr=subprocess.STDOUT,
    )


def _ask_everything(node: Node, robot: str) -> list[tuple[str, object]]:
    """Every query of the protocol against the live processes: (type, message) for requests and answers."""
    asked = [
        (keys.MAP, keys.WORLD_ID, MapRequest(include_grid=True)),
        (keys.MAP, keys.WORLD_ID, MapRequest(include_grid=False)),
        (keys.REGISTER, keys.WORLD_ID, RobotRegistration(robot="probe", spawn=Pose(x=30.0, y=2.0))),
        (keys.SUBMIT, "s1", TaskSubmission(start=Point(x=6.0, y=8.0), goal=Point(x=10.0, y=12.0), client_ref="c")),
        (keys.TASKS, "*", TaskQuery()),
        (keys.HELP_LIST, "*", HelpQuery()),
        (keys.BT_TREE, robot, BtTreeRequest(with_xml=True)),
    ]
    seen: list[tuple[str, object]] = []
    for topic, speaker, request in asked:
        answers = []
        for _ in range(20):  # a queryable reaches the router a moment after its process is ready
            answers = node.query(topic, speaker, request, timeout=5.0)
            if answers:
                break
            time.sleep(0.2)
        assert answers, f"nobody answered {type(request).__name__} on {topic.name}"
        seen += [(type(request).__name__, request)] + [(type(a).__name__, a) for a in answers]
    # A request the world cannot decode: its ErrorReply (the one synthetic query).
    replies = node.session.get(node.keys.key(keys.MAP, keys.WORLD_ID), payload=b"\xc1", timeout=5.0)
    for reply in replies:
        if reply.ok is not None:
            seen.append(("ErrorReply", decode(reply.ok.payload.to_bytes(), ErrorReply)))
    return seen


def _publish_synthetic(node: Node) -> None:
    """The published types a short run does not reach, sent through the run's router so the spy records them."""
    for topic, msg, subject in (
        (keys.HELP, minimal(HelpCall), None),
        (keys.TRANSFER, minimal(TaskTransfer), "r2"),
        (keys.TRANSFER_ACK, minimal(TransferAck), "r1"),
    ):
        node.session.put(node.keys.key(topic, "probe", subject, "robot"), encode(msg))


@pytest.mark.timeout(600)  # a whole run as OS processes; minutes on a loaded 2-core machine
def test_live_traffic_of_every_message_type_matches_the_committed_schemas(tmp_path: Path):
    validators = _validators()
    scenario = tmp_path / "contract.toml"
    scenario.write_text(SCENARIO)
    results, spy_out = tmp_path / "results", tmp_path / "spy.jsonl"
    run = subprocess.Popen(
        btfleet_cmd("run", str(scenario), "--results", str(results), "--sim-time-limit", "450", "--progress", "plain"),
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"},
        stdout=(tmp_path / "run.log").open("w"),
        stderr=subprocess.STDOUT,
    )
    spy = node = None
    try:
        layout = wait_for(lambda: _layout(results / "layout.json"), timeout=60, what="the run's layout")
        spy = _spy(layout["fleet"], layout["router"], spy_out)
        node = Node(TransportSettings(mode="client", connect=[layout["router"]]), layout["fleet"], "client", "probe")
        wait_for(lambda: '"RobotState"' in spy_out.read_text(), 60, 0.2, "the spy's first robot state")
        queried = _ask_everything(node, layout["robots"][0]["id"])
        _publish_synthetic(node)
        assert run.wait(timeout=400) in (0, 1), (tmp_path / "run.log").read_text()[-3000:]
        time.sleep(0.5)
    finally:
        if node is not None:
            node.close()
        for proc in (spy, run):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=10)

    recorded = [json.loads(line) for line in spy_out.read_text().splitlines() if line.startswith("{")]
    messages = [(r["type"], r["msg"]) for r in recorded] + [(name, to_jsonable(m)) for name, m in queried]
    # Task has no topic of its own: it travels inside Award (and TaskTransfer); check it on its own too.
    messages += [("Task", r["msg"]["task"]) for r in recorded if r["type"] == "Award" and r["msg"].get("task")]
    by_type: dict[str, int] = {}
    for name, doc in messages:
        # Every message of the rare types, the first PER_TYPE of the streams (states, clocks, commands, ...):
        # validating every one of thousands of scans would take minutes on a loaded machine.
        if by_type.get(name, 0) >= PER_TYPE and name != "Bid":
            continue
        errors = sorted(validators[name].iter_errors(doc), key=lambda e: list(e.path))
        assert not errors, f"{name} {json.dumps(doc)[:300]}: {errors[0].message} at {list(errors[0].path)}"
        by_type[name] = by_type.get(name, 0) + 1
    every = {m.__name__ for m in MESSAGES}
    assert set(by_type) == every, f"no message of type {sorted(every - set(by_type))}"
    cannot = [m for name, m in messages if name == "Bid" and m["kind"] == "cannot"]
    assert cannot and all(m["value"] == "Infinity" for m in cannot), "a live CANNOT bid with an infinite value"
    synthetic_puts = {"HelpCall", "TaskTransfer", "TransferAck"}
    live = {r["type"] for r in recorded if r["key"].split("/")[3] != "probe"} | {n for n, _ in queried}
    live |= {"Task"} if "Award" in live else set()  # the live Awards carried their tasks
    live -= {"ErrorReply"}  # answered to the malformed request only
    print("live:", sorted(live), "synthetic only:", sorted(set(by_type) - live))
    assert set(by_type) - live <= SYNTHETIC, sorted(set(by_type) - live - SYNTHETIC)
    assert {r["type"] for r in recorded if r["key"].split("/")[3] == "probe"} == synthetic_puts


def test_an_infinite_bid_in_json_matches_its_schema_and_a_string_elsewhere_does_not():
    """The JSON form of +inf is the string the schema names; where a field is bounded, that string is refused."""
    validators = _validators()
    doc = to_jsonable(cannot_bid(battery_pct=50))
    assert doc["value"] == "Infinity"
    validators["Bid"].validate(doc)
    assert not validators["Bid"].is_valid({**doc, "battery_pct": "Infinity"})  # Percent is bounded: never inf
    assert not validators["Bid"].is_valid({**doc, "value": "NaN"})  # NaN fails msgspec's ge=0 too
    assert not validators["Bid"].is_valid({**doc, "value": -1})
