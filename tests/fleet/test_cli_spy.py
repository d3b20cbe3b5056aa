"""``btfleet protocol spy`` filters (--topic, --exclude, --type) and one-line errors without a router."""

from __future__ import annotations

import json
import subprocess
import time

import pytest

from protocol import keys
from protocol.codec import encode
from protocol.messages import Bid, Clock, Pose, RobotState, StepDone
from protocol.transport import EXIT_UNREACHABLE
from tests.conftest import REPO, btfleet_cmd, free_port


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(btfleet_cmd(*args), cwd=REPO, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(
    "args",
    [("protocol", "spy"), ("world", "--map", "paper"), ("robot", "--id", "r1"), ("dashboard", "--port", "0")],
    ids=["spy", "world", "robot", "dashboard"],
)
def test_without_a_router_every_command_says_so_in_one_line_with_the_same_status(args):
    out = _run(*args, "--connect", f"tcp/127.0.0.1:{free_port()}")
    assert out.returncode == EXIT_UNREACHABLE, out.stderr[-2000:]
    lines = [line for line in out.stderr.splitlines() if line.strip() and " INFO " not in line]
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr[-2000:]
    assert lines[0].startswith("error: cannot open a Zenoh client session on tcp/127.0.0.1:")
    assert ".cargo" not in lines[0]


def test_bad_filters_are_refused_in_one_line_before_connecting():
    for args, text in [
        (("--type", "Bidd"), "--type: unknown message type Bidd (known: AuctionAnnouncement,"),
        (("--topic", "a//b"), "--topic: 'a//b' is not a key pattern"),
        (("--exclude", "/"), "--exclude: empty pattern"),
    ]:
        out = _run("protocol", "spy", *args, "--connect", f"tcp/127.0.0.1:{free_port()}")
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert out.stderr.startswith(f"error: {text}"), out.stderr


def _bid(robot: str) -> Bid:
    return Bid(auction_id="s1-0001", round=0, robot=robot, value=2.5, pose=Pose(x=1, y=1), battery_pct=90)


def _spy(fleet: str, endpoint: str, *filters: str) -> subprocess.Popen:
    cmd = btfleet_cmd("protocol", "spy", "--fleet", fleet, "--connect", endpoint, "--log-level", "WARNING", *filters)
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_spy_prints_only_what_the_filters_keep(router_endpoint, fleet, make_node):
    robot1, robot2, world = make_node("robot", "r1"), make_node("robot", "r2"), make_node("world", keys.WORLD_ID)
    spies = {
        "bids but r2's": _spy(fleet, router_endpoint, "--type", "Bid", "--exclude", "robot/r2/**", "--count", "3"),
        "state topic": _spy(fleet, router_endpoint, "--topic", "state", "--count", "3"),
        "all but clock and step_done": _spy(
            fleet, router_endpoint, "--exclude", "clock", "--exclude", "step_done", "--count", "6"
        ),
    }
    state = RobotState(robot="r1", pose=Pose(x=1, y=2), battery_pct=80, stamp=0.0, step=1)
    deadline = time.monotonic() + 30
    while any(p.poll() is None for p in spies.values()) and time.monotonic() < deadline:
        world.session.put(world.keys.key(keys.CLOCK, keys.WORLD_ID), encode(Clock(t=0.2, step=1, dt=0.2)))
        world.session.put(world.keys.key(keys.ROBOT_STATE, keys.WORLD_ID, "r1"), encode(state))
        for node in (robot1, robot2):
            node.session.put(node.keys.key(keys.BID, node.id, "s1"), encode(_bid(node.id)))
            node.session.put(node.keys.key(keys.STEP_DONE, node.id), encode(StepDone(participant=node.id, step=1)))
        time.sleep(0.2)
    printed = {}
    for name, proc in spies.items():
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, f"{name}: {err[-2000:]}"
        printed[name] = [json.loads(line) for line in out.splitlines()]
    bids = printed["bids but r2's"]
    assert len(bids) == 3 and {(b["type"], b["msg"]["robot"]) for b in bids} == {("Bid", "r1")}
    states = printed["state topic"]
    assert len(states) == 3 and {s["key"] for s in states} == {f"btfleet/{fleet}/world/{keys.WORLD_ID}/state/r1"}
    rest = printed["all but clock and step_done"]
    assert len(rest) == 6 and {r["type"] for r in rest} == {"Bid", "RobotState"}
