"""docs/ros2.md: its fleet file is a valid fleet file whose robots' command lines parse, and the hashes three
types had on a ROS 2 Jazzy system on rmw_zenoh (public test data of another project) are btfleet's."""

from __future__ import annotations

import re
import shlex

from fleet.launch import load
from protocol.ros2 import messages as m
from robot_agent.options import parse
from robot_agent.platforms.ros2 import Ros2Settings
from tests.conftest import REPO

#: As recorded from a ROS 2 Jazzy TurtleBot 3 + Nav2 simulation on rmw_zenoh (liveliness tokens and data keys).
JAZZY = {
    m.ODOMETRY: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    m.TWIST: "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    m.OCCUPANCY_GRID: "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7",
}


def test_hashes_seen_on_a_jazzy_system_are_btfleets():
    assert {t: m.TYPE_HASH[t] for t in JAZZY} == JAZZY


def test_the_fleet_file_in_the_docs_is_valid(tmp_path):
    text = (REPO / "docs" / "ros2.md").read_text()
    (block,) = re.findall(r"```toml\n(.*?)```", text, re.S)
    path = tmp_path / "tb.toml"
    path.write_text(block)
    plan = load(path, env={}, cwd=tmp_path)
    robots = [p for p in plan.processes if p.group == "robots"]
    assert [p.name for p in robots] == ["robot@tb1", "robot@tb2"]
    assert plan.connect == ["tcp/127.0.0.1:7447"]
    for proc in robots:
        command = re.search(r'command = "(btfleet robot [^"]+)"', block).group(1).replace("{instance}", "tb1")
        args = parse(shlex.split(command)[2:], {})
        settings = Ros2Settings.parse(args.ros_namespace, args.ros_domain, args.ros_topic, args.ros_twist_stamped,
                                      args.ros_spawn)  # fmt: skip
        assert args.platform == "ros2" and settings.namespace == "/tb1"
        assert settings.topics["amcl_pose"] == "amcl_pose"
        assert "--platform" in proc.argv and "ros2" in proc.argv
