"""``btfleet robot --platform ros2`` against a ROS 2 robot played by zenoh-ros2-sdk: the robot reads odom,
amcl_pose, battery_state, scan and the map from its topics, publishes cmd_vel (TwistStamped here), shows
in the ROS 2 graph, refuses bad samples (counted, logged once, dropped), and without a map ends with a
one-line error naming the topic."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time

import pytest

from protocol import keys
from protocol.messages import BtBlackboard, RobotInfo
from protocol.ros2 import messages as m
from protocol.ros2 import names
from protocol.transport import Envelope, TransportSettings, open_session
from tests.conftest import REPO, btfleet_cmd, read_line_with
from tests.world_server.client import WorldClient

pytestmark = pytest.mark.e2e
ARENA = "tests/world_server/maps/arena.toml"


class FakeRobot:
    """The ROS 2 side of a robot under /tb1, published by the SDK at 20 Hz from a thread."""

    def __init__(self, peer, grid) -> None:
        self.peer, self.grid = peer, grid
        self.odom = (2.0, 3.0, 0.0)
        self.odom_nan = False
        self.battery = 0.42
        self.pubs = {
            "odom": peer.publisher("/tb1/odom", m.ODOMETRY),
            "battery": peer.publisher("/tb1/battery_state", m.BATTERY_STATE),
            "scan": peer.publisher("/tb1/scan", m.LASER_SCAN),
            "map": peer.publisher("/map", m.OCCUPANCY_GRID),
            "amcl": peer.publisher("/tb1/amcl_pose", m.POSE_COV_STAMPED),
        }
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def put(self, name: str, typename: str, msg) -> None:
        self.pubs[name].publish(**{f: getattr(msg, f) for f, _ in m.STORE.fielddefs[typename][1]})

    def amcl(self, x: float, y: float, yaw: float) -> None:
        self.put("amcl", m.POSE_COV_STAMPED, m.pose_with_covariance_stamped(time.time_ns(), "map", x, y, yaw))

    def _run(self) -> None:
        i, info = 0, self.grid.info
        origin = (info.origin.x, info.origin.y, info.origin.theta)
        while not self.stop.is_set():
            ns = time.time_ns()
            x, y, yaw = (math.nan, math.nan, 0.0) if self.odom_nan else self.odom
            self.put("odom", m.ODOMETRY, m.odometry(ns, "odom", "base_link", x, y, yaw, 0.0, 0.0))
            self.put("battery", m.BATTERY_STATE, m.battery_state(ns, "base_link", self.battery, m.DISCHARGING))
            self.put("scan", m.LASER_SCAN, m.laser_scan(ns, "base_link", -math.pi, math.tau / 16, 5.0,
                                                        [1.0, math.inf, math.nan, 2.0] * 4, 0.05))  # fmt: skip
            if i % 10 == 0:  # map_server latches it; the SDK has no publisher cache, so say it again
                self.put("map", m.OCCUPANCY_GRID, m.occupancy_grid(ns, "map", info.resolution, info.width,
                                                                    info.height, origin, self.grid.data))  # fmt: skip
            i += 1
            time.sleep(0.05)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(2)


@pytest.fixture
def world_clock(spawn, router_endpoint, fleet):
    """A btfleet world (no --ros2): the fleet's clock and the stations' map; returns its map."""
    proc = spawn(btfleet_cmd("world", "--fleet", fleet, "--connect", router_endpoint, "--map", ARENA))
    read_line_with(proc, "world ready", timeout=30)
    client = WorldClient(router_endpoint, fleet, "probe", alive=False)
    grid = client.get_map()
    client.close()
    return grid


def _robot(spawn, router_endpoint, fleet, *extra):
    return spawn(btfleet_cmd("robot", "--id", "r1", "--fleet", fleet, "--connect", router_endpoint, "--cid-db",
                             ":memory:", "--platform", "ros2", *extra))  # fmt: skip


def test_a_ros2_robot_drives_through_its_topics(spawn, router_endpoint, fleet, world_clock, ros_peer, make_node):
    fake = FakeRobot(ros_peer, world_clock)
    cmds, lock = ros_peer.subscribe("/tb1/cmd_vel", m.TWIST_STAMPED)
    watcher = make_node("client", "watch")
    watcher.subscribe([watcher.keys.key(keys.BT_BLACKBOARD, "r1"), watcher.keys.key(keys.ROBOT_INFO, "r1")])
    seen: dict = {"bb": {}, "info": None}

    def poll(timeout=0.05):
        watcher.inbox.wait(timeout)
        for item in watcher.inbox.drain():
            if isinstance(item, Envelope) and isinstance(item.msg, BtBlackboard):
                seen["bb"].update(item.msg.entries)
            elif isinstance(item, Envelope) and isinstance(item.msg, RobotInfo):
                seen["info"] = item.msg

    def until(pred, what, timeout=20.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            poll()
            if pred():
                return
        raise AssertionError(f"timed out waiting for {what}; blackboard {seen['bb']}, info {seen['info']}")

    try:
        proc = _robot(spawn, router_endpoint, fleet, "--ros-namespace", "tb1", "--ros-twist-stamped",
                      "--ros-topic", "amcl_pose=amcl_pose", "--connect-timeout", "20")  # fmt: skip
        read_line_with(proc, "robot r1 ready", timeout=60)
        # The robot is a ROS 2 node with its publisher and subscriptions.
        topics = ros_peer.topics()
        assert m.TWIST_STAMPED in topics["/tb1/cmd_vel"]
        assert {t: m.ODOMETRY in topics.get(t, []) for t in ["/tb1/odom"]} == {"/tb1/odom": True}
        assert m.POSE_COV_STAMPED in topics["/tb1/amcl_pose"] and m.OCCUPANCY_GRID in topics["/map"]
        # Pose from odom (map = odom until AMCL speaks), battery 0..1 -> %.
        until(lambda: seen["bb"].get("pose") == [2.0, 3.0, 0.0] and seen["bb"].get("battery") == 42.0, "odom pose")
        # AMCL fixes map -> odom; odometry moves the robot between AMCL updates (REP 105).
        fake.amcl(5.0, 6.0, math.pi / 2)
        time.sleep(0.3)
        fake.odom = (2.5, 3.0, 0.0)
        until(lambda: seen["bb"].get("pose") == [5.0, 6.5, 1.57], "the AMCL-corrected pose")
        with lock:
            got = list(cmds)
        assert got and all(c.header.frame_id == "base_link" for c in got), "no TwistStamped on /tb1/cmd_vel"
        assert all(math.isfinite(c.twist.linear.x) for c in got)

        # Bad input: counted, logged once per kind, dropped; the robot carries on.
        raw = open_session(TransportSettings(mode="client", connect=[router_endpoint]))
        odom_key = names.topic_key(0, "/tb1/odom", m.ODOMETRY, m.TYPE_HASH[m.ODOMETRY])
        for _ in range(2):
            raw.put(odom_key, b"\x00\x01\x00\x00broken")
            raw.put(names.topic_key(0, "/tb1/odom", m.ODOMETRY, "RIHS01_" + "1" * 64), m.encode(
                m.odometry(0, "odom", "base_link", 9, 9, 0, 0, 0)))  # fmt: skip
        raw.close()
        fake.odom_nan = True
        fake.battery = 1.5
        time.sleep(0.5)
        fake.odom_nan, fake.battery = False, 0.42
        expected = {"ros2 odom: malformed CDR", "ros2 odom: type hash", "ros2 odom: bad value",
                    "ros2 battery_state: bad value"}  # fmt: skip
        until(lambda: seen["info"] is not None and expected <= set(seen["info"].rejected), "the refusals in RobotInfo")
        rejected = seen["info"].rejected
        assert rejected["ros2 odom: malformed CDR"] == 2 and rejected["ros2 odom: type hash"] == 2
        assert rejected["ros2 odom: bad value"] >= 2  # every NaN odometry sample, about ten
        until(lambda: seen["bb"].get("pose") == [5.0, 6.5, 1.57], "the pose after the bad samples")
        assert proc.poll() is None, "the robot died of bad input"
    finally:
        fake.close()
    proc.terminate()
    proc.wait(10)
    log = proc.stderr.read()
    for kind in ("malformed CDR", "type hash", "bad value"):
        lines = [line for line in log.splitlines() if "dropped a odom sample" in line and f"({kind};" in line]
        assert len(lines) == 1, f"{kind}: logged {len(lines)} times:\n{log[-3000:]}"
    assert "Traceback" not in log


def test_no_map_ends_the_robot_with_one_line_naming_the_topic(spawn, router_endpoint, fleet, world_clock):
    proc = _robot(spawn, router_endpoint, fleet, "--ros-namespace", "/tb9", "--connect-timeout", "2")
    assert proc.wait(60) == 2
    err = proc.stderr.read().strip().splitlines()
    assert err[-1] == "error: robot r1 could not start: no map on /map (nav_msgs/msg/OccupancyGrid) within 2 s"
    assert not any("Traceback" in line for line in err)


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--platform", "ros2", "--ros-topic", "wheels=x"], "--ros-topic 'wheels=x': use FEATURE=NAME"),
        (["--platform", "ros2", "--ros-topic", "odom="], "odom cannot be switched off"),
        (["--platform", "ros2", "--ros-topic", "scan=la-ser"], "is not a ROS 2 name"),
        (["--platform", "ros2", "--ros-namespace", "/tb-1"], "--ros-namespace"),
        (["--platform", "ros2", "--ros-domain", "300"], "--ros-domain 300 is not in the range 0..232"),
        (["--platform", "ros3"], "--platform 'ros3': use world or ros2"),
        (["--ros-spawn"], "the --ros-* options need --platform ros2"),
    ],
)
def test_bad_ros2_options_exit_2_naming_them(argv, says):
    out = subprocess.run([sys.executable, "-m", "robot_agent", "--id", "r1", *argv], capture_output=True, text=True,
                         timeout=60, cwd=REPO)  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert says in out.stderr and "Traceback" not in out.stderr
