"""``btfleet world --ros2`` seen from a ROS 2 client no one here wrote (zenoh-ros2-sdk): it lists the topics with
their types, receives and decodes every published type, and drives a simulated robot with cmd_vel; what goes
over the wire carries rosbags' type hashes and rmw_zenoh's attachment; bad cmd_vel samples are refused."""

from __future__ import annotations

import itertools
import math
import threading
import time

import pytest
from zenoh_ros2_sdk.attachment import Attachment as SdkAttachment

from protocol.messages import WorldEventKind
from protocol.ros2 import messages as m
from protocol.ros2 import names
from protocol.transport import TransportSettings, open_session
from tests.conftest import btfleet_cmd, read_line_with

pytestmark = pytest.mark.e2e
ARENA = "tests/world_server/maps/arena.toml"


@pytest.fixture
def ros_world(spawn, router_endpoint, fleet, robots):
    """A free-running world speaking ROS 2 with robot r1 registered; returns the btfleet test client of r1."""
    proc = spawn(btfleet_cmd("world", "--fleet", fleet, "--connect", router_endpoint, "--map", ARENA, "--ros2"))
    read_line_with(proc, "world ready", timeout=30)
    r1 = robots("r1")
    reply = r1.register(radius_m=0.25, max_v=0.5, max_w=1.5, spawn=None)
    assert reply.accepted, reply
    r1.wait(lambda: r1.latest is not None, 10, "r1's first state")
    return r1


def _wait(got, lock, n=1, timeout=10.0, what=""):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with lock:
            if len(got) >= n:
                return list(got)
        time.sleep(0.02)
    raise AssertionError(f"received {len(got)} of {n} {what} within {timeout} s")


def test_a_ros2_client_lists_receives_and_drives(ros_world, ros_peer):
    r1 = ros_world
    topics = ros_peer.topics()
    assert {t: topics.get(t) for t in ("/map", "/clock", "/r1/odom", "/r1/scan", "/r1/battery_state", "/r1/tf",
                                       "/r1/cmd_vel")} == {
        "/map": [m.OCCUPANCY_GRID], "/clock": [m.CLOCK], "/r1/odom": [m.ODOMETRY], "/r1/scan": [m.LASER_SCAN],
        "/r1/battery_state": [m.BATTERY_STATE], "/r1/tf": [m.TF_MESSAGE], "/r1/cmd_vel": [m.TWIST],
    }  # fmt: skip
    subs = {
        name: ros_peer.subscribe(topic, typename, latched=name == "map")
        for name, topic, typename in [
            ("map", "/map", m.OCCUPANCY_GRID), ("odom", "/r1/odom", m.ODOMETRY), ("scan", "/r1/scan", m.LASER_SCAN),
            ("battery", "/r1/battery_state", m.BATTERY_STATE), ("tf", "/r1/tf", m.TF_MESSAGE),
            ("clock", "/clock", m.CLOCK),
        ]
    }  # fmt: skip
    grid = r1.get_map()
    (ros_map,) = _wait(*subs["map"], what="latched /map (joined after it was published)")
    assert (ros_map.info.width, ros_map.info.height) == (grid.info.width, grid.info.height)
    assert ros_map.info.resolution == pytest.approx(grid.info.resolution)
    assert ros_map.data.tobytes() == grid.data and ros_map.header.frame_id == "map"

    odom = _wait(*subs["odom"], what="odom")[-1]
    spawn = r1.latest.pose
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
    assert m.pose_of(odom.pose.pose)[:2] == pytest.approx((spawn.x, spawn.y), abs=1e-6)
    _wait(*subs["battery"], what="battery_state")
    r1.poll(0.2)
    battery = subs["battery"][0][-1]
    assert 0.0 < battery.percentage <= 1.0
    assert battery.percentage == pytest.approx(r1.latest.battery_pct / 100, abs=0.01)
    assert battery.power_supply_status == m.DISCHARGING
    scan = _wait(*subs["scan"], what="scan")[-1]
    assert len(scan.ranges) == len(r1.latest.scan.ranges) > 0 and scan.range_max == pytest.approx(5.0)
    tf = _wait(*subs["tf"], what="tf")[-1]
    assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == [("odom", "base_link")]
    clock = _wait(*subs["clock"], 2, what="clock")
    assert m.stamp_ns(clock[-1].clock) > m.stamp_ns(clock[0].clock)

    pub = ros_peer.publisher("/r1/cmd_vel", m.TWIST)
    vector = m.STORE.types["geometry_msgs/msg/Vector3"]
    x0 = m.pose_of(odom.pose.pose)[0]
    for _ in range(30):
        pub.publish(linear=vector(x=0.4, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0))
        time.sleep(0.05)
    moved = _wait(*subs["odom"], what="odom")[-1]
    assert m.pose_of(moved.pose.pose)[0] > x0 + 0.3, "cmd_vel over ROS 2 did not move the robot"
    assert moved.twist.twist.linear.x == pytest.approx(0.4, abs=0.05)
    r1.poll(0.1)
    assert r1.latest.pose.x > spawn.x + 0.3, "the world's own RobotState did not move either"


def test_the_wire_carries_rosbags_hashes_and_rmw_zenoh_attachments(ros_world, router_endpoint):
    """A raw Zenoh session reads the data keys, liveliness tokens and attachments as any rmw_zenoh node would."""
    session = open_session(TransportSettings(mode="client", connect=[router_endpoint]))
    seen: dict[str, list[bytes]] = {}
    lock = threading.Lock()

    def on_sample(sample):
        with lock:
            seen.setdefault(str(sample.key_expr), []).append(sample.attachment.to_bytes())

    sub = session.declare_subscriber("0/**", on_sample)
    wanted = {"clock", "r1/odom", "r1/scan", "r1/battery_state", "r1/tf"}

    def topics():
        with lock:
            return {k.split("/", 1)[1].rsplit("/", 2)[0] for k, v in seen.items() if len(v) >= 3}

    try:
        deadline = time.monotonic() + 20
        while not wanted <= topics() and time.monotonic() < deadline:
            time.sleep(0.05)
        tokens = [str(r.ok.key_expr) for r in session.liveliness().get("@ros2_lv/0/**", timeout=2.0) if r.ok]
    finally:
        sub.undeclare()
        session.close()
    with lock:
        keys = dict(seen)
    types = {names.dds_type_name(t): t for t in m.TYPES}
    assert {k.split("/", 1)[1].rsplit("/", 2)[0] for k in keys} >= wanted
    for key, attachments in keys.items():
        dds, type_hash = names.split_key(key)
        assert type_hash == m.STORE.hash_rihs01(types[dds]), key
        parsed = [SdkAttachment.from_bytes(a) for a in attachments]
        seqs = [a.sequence_id for a in parsed]
        # rising one by one, but a best-effort or congested sample may be dropped on the way
        assert all(b > a for a, b in itertools.pairwise(seqs)) and seqs[-1] - seqs[0] >= len(seqs) - 1, key
        assert all(len(a.gid) == names.GID_SIZE for a in parsed) and len({a.gid for a in parsed}) == 1
        assert abs(parsed[-1].timestamp_ns - time.time_ns()) < 10e9
    assert any(t.endswith("/NN/%/%r1/btfleet_world") for t in tokens), tokens
    for token in (t for t in tokens if "/MP/" in t or "/MS/" in t):
        dds, type_hash = token.split("/")[-3:-1]
        assert type_hash == m.STORE.hash_rihs01(types[dds]), token


def test_bad_cmd_vel_is_counted_and_dropped(ros_world, router_endpoint):
    r1 = ros_world
    session = open_session(TransportSettings(mode="client", connect=[router_endpoint]))
    try:
        twist_key = names.topic_key(0, "/r1/cmd_vel", m.TWIST, m.TYPE_HASH[m.TWIST])
        wrong = names.topic_key(0, "/r1/cmd_vel", m.TWIST, "RIHS01_" + "0" * 64)
        session.put(twist_key, b"\x00\x01\x00\x00not-a-twist")
        session.put(wrong, m.encode(m.twist(0.1, 0.0)))
        session.put(twist_key, m.encode(m.twist(math.nan, 0.0)))
        session.put(names.topic_key(0, "/r1/cmd_vel", m.ODOMETRY, m.TYPE_HASH[m.ODOMETRY]),
                    m.encode(m.odometry(0, "odom", "base_link", 0, 0, 0, 0, 0)))  # fmt: skip

        def refusals():
            return [e for e in r1.events if e.kind == WorldEventKind.REJECTED]

        r1.wait(lambda: len(refusals()) >= 4, 10, "four REJECTED events")
        rejected = refusals()
        details = " | ".join(e.detail for e in rejected)
        assert "malformed CDR" in details and "type hash" in details and "expected" in details, details
        assert all(e.robot == "r1" for e in rejected)
        # the world carries on and still obeys good commands
        session.put(twist_key, m.encode(m.twist(0.3, 0.0)))
        r1.wait(lambda: r1.latest.velocity.v > 0.1, 5, "r1 to obey a good cmd_vel after bad ones")
    finally:
        session.close()
