"""``btfleet robot`` checks its inputs before it creates or sends anything (issue 20): a bad ``--tree`` is refused
in one line with a live router, and the robot published nothing and created no CID database."""

from __future__ import annotations

import os
import subprocess
import time

import pytest

from protocol.transport import EXIT_UNREACHABLE, Envelope
from tests.conftest import REPO, btfleet_cmd, free_port

BAD_TREES = {
    "malformed": ("<root BTCPP_format='4'><BehaviorTree ID='T'><Sequence>", "malformed XML"),
    "unknown leaf": (
        "<root BTCPP_format='4' main_tree_to_execute='T'><BehaviorTree ID='T'>"
        "<Sequence><Perception/><FlyToTheMoon/></Sequence></BehaviorTree></root>",
        "FlyToTheMoon",
    ),
}


def _robot(tmp_path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "BTFLEET_DATA_DIR": str(tmp_path / "data")}
    return subprocess.run(
        btfleet_cmd("robot", "--id", "r1", *args), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60
    )


@pytest.mark.parametrize("case", sorted(BAD_TREES))
def test_a_bad_tree_is_refused_before_anything_is_created_or_sent(case, tmp_path, make_node, router_endpoint, fleet):
    xml, text = BAD_TREES[case]
    tree = tmp_path / "tree.xml"
    tree.write_text(xml)
    watch = make_node("client", "watch")
    watch.subscribe(watch.keys.everything())
    out = _robot(tmp_path, "--tree", str(tree), "--fleet", fleet, "--connect", router_endpoint)
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --tree: ") and text in lines[0], out.stderr[-2000:]
    assert "no BehaviorTree None" not in out.stderr
    time.sleep(0.3)  # anything the robot had put would be here by now
    assert [item for item in watch.inbox.drain() if isinstance(item, Envelope)] == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tree.xml"], "no CID database, in the data directory or here"


def test_a_good_tree_passes_the_check_and_the_robot_goes_on_to_its_router(tmp_path):
    tree = REPO / "robot_agent" / "trees" / "robot.xml"
    out = _robot(tmp_path, "--tree", str(tree), "--connect", f"tcp/127.0.0.1:{free_port()}")
    assert out.returncode == EXIT_UNREACHABLE and "cannot open a Zenoh client session" in out.stderr, out.stderr
    assert not any(tmp_path.iterdir())


def test_a_robot_that_never_registered_sends_no_velocity_command_when_it_closes(make_node, router_endpoint, fleet):
    from protocol.transport import TransportSettings
    from robot_agent.agent import RobotAgent, RobotConfig

    watch = make_node("client", "watch")
    watch.subscribe(watch.keys.everything())
    agent = RobotAgent(RobotConfig(fleet=fleet, id="r1"), TransportSettings(connect=[router_endpoint]))
    agent.close()  # as after a refused registration: the body of that id may be another process's
    time.sleep(0.3)
    assert [type(item.msg).__name__ for item in watch.inbox.drain() if isinstance(item, Envelope)] == []
