"""rmw_zenoh's wire vocabulary (protocol.ros2): names, keys, tokens, QoS, attachment and type hashes, checked
against rosbags and against zenoh-ros2-sdk's own (independent) encoders, decoders and RIHS01 hashing."""

from __future__ import annotations

import subprocess
import sys

import pytest
from zenoh_ros2_sdk.attachment import Attachment as SdkAttachment
from zenoh_ros2_sdk.qos import QosDurability, QosProfile, QosReliability
from zenoh_ros2_sdk.utils import get_type_hash, load_dependencies_recursive, ros2_to_dds_type

from protocol.ros2 import messages as m
from protocol.ros2 import names
from tests.conftest import REPO
from tests.ros2.sdk import STORE


def test_names_resolve_under_the_namespace_and_refuse_bad_ones():
    assert names.resolve("/tb1", "odom") == "/tb1/odom"
    assert names.resolve("/", "cmd_vel") == "/cmd_vel"
    assert names.resolve("/tb1", "/map") == "/map"
    assert names.namespace("tb1/") == "/tb1" and names.namespace("") == "/"
    for bad in ("1odom", "od-om", "a//b", "odom/", "~/odom"):
        with pytest.raises(names.RosNameError):
            names.resolve("/tb1", bad)
    with pytest.raises(names.RosNameError):
        names.namespace("/tb-1")


def test_keys_and_tokens_follow_rmw_zenoh():
    h = m.TYPE_HASH[m.ODOMETRY]
    assert names.topic_key(0, "/tb1/odom", m.ODOMETRY, h) == f"0/tb1/odom/nav_msgs::msg::dds_::Odometry_/{h}"
    assert names.dds_type_name(m.ODOMETRY) == ros2_to_dds_type(m.ODOMETRY)
    assert names.node_token(3, "abc", 7, "/tb1", "btfleet_r1") == "@ros2_lv/3/abc/7/7/NN/%/%tb1/btfleet_r1"
    token = names.endpoint_token(0, "abc", 7, 9, names.EntityKind.PUBLISHER, "/", "n", "/map", m.OCCUPANCY_GRID,
                                 m.TYPE_HASH[m.OCCUPANCY_GRID], names.QOS_MAP)  # fmt: skip
    assert token == (f"@ros2_lv/0/abc/7/9/MP/%/%/n/%map/nav_msgs::msg::dds_::OccupancyGrid_/"
                     f"{m.TYPE_HASH[m.OCCUPANCY_GRID]}/:1:,1:,:,:,,")  # fmt: skip


def test_qos_tokens_decode_as_the_sdk_reads_them():
    assert names.QOS_DEFAULT.token() == "::,10:,:,:,,"
    latched = QosProfile.decode(names.QOS_MAP.token())
    assert latched.durability == QosDurability.TRANSIENT_LOCAL and latched.history_depth == 1
    sensor = QosProfile.decode(names.QOS_SENSOR.token())
    assert sensor.reliability == QosReliability.BEST_EFFORT and sensor.history_depth == 5
    assert QosProfile.decode(names.QOS_DEFAULT.token()) == QosProfile()


def test_attachment_round_trips_with_the_sdk():
    gid = names.gid("@ros2_lv/0/abc/1/2/MP/%/%/n/%odom/x/y/z")
    ours = names.Attachment(42, 1_700_000_000_123_456_789, gid)
    theirs = SdkAttachment.from_bytes(ours.encode())
    assert (theirs.sequence_id, theirs.timestamp_ns, theirs.gid) == (42, 1_700_000_000_123_456_789, gid)
    assert names.Attachment.decode(SdkAttachment(7, 99, gid).to_bytes()) == names.Attachment(7, 99, gid)
    for bad in (b"", b"\x00" * 16, ours.encode()[:-1], ours.encode() + b"x"):
        with pytest.raises(ValueError):
            names.Attachment.decode(bad)


@pytest.mark.parametrize("typename", m.TYPES)
def test_type_hashes_match_rosbags_and_the_sdk(typename, msg_dir):
    """The hash btfleet sends is rosbags' RIHS01 hash, and zenoh-ros2-sdk computes the same from the .msg files."""
    from zenoh_ros2_sdk import message_registry

    assert m.TYPE_HASH[typename] == STORE.hash_rihs01(typename)
    assert m.TYPE_HASH[typename].startswith("RIHS01_") and len(m.TYPE_HASH[typename]) == 7 + 64
    message_registry._registry = None
    registry = message_registry.get_registry(str(msg_dir))
    text = registry.get_msg_file_path(typename).read_text()
    deps = load_dependencies_recursive(typename, text, registry)
    assert get_type_hash(typename, text, deps) == m.TYPE_HASH[typename]


def test_cdr_round_trips_and_malformed_cdr_is_refused():
    odom = m.odometry(5, "odom", "base_link", 1.5, -2.0, 0.7, 0.3, -0.1)
    back = m.decode(m.encode(odom), m.ODOMETRY)
    assert m.pose_of(back.pose.pose) == pytest.approx((1.5, -2.0, 0.7))
    assert m.velocity_of(back.twist.twist) == pytest.approx((0.3, -0.1))
    assert m.velocity_of(m.decode(m.encode(m.twist_stamped(1, "base_link", 0.2, 0.4)), m.TWIST_STAMPED)) == (
        pytest.approx(0.2), pytest.approx(0.4))  # fmt: skip
    for bad in (b"", b"garbage!", m.encode(odom)[:40], b"\x00\x01\x00\x00" + b"\xff" * 8):
        with pytest.raises(m.RosDecodeError):
            m.decode(bad, m.ODOMETRY)


def test_rosbags_stays_out_of_a_robot_without_ros2():
    """The robot's import path without --platform ros2 loads neither rosbags nor the ROS 2 modules."""
    code = (
        "import sys, robot_agent.__main__, robot_agent.entry, robot_agent.agent, robot_agent.platforms.world; "
        "print(sorted(k for k in sys.modules if k.startswith(('rosbags', 'protocol.ros2', 'zenoh_ros2_sdk'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=REPO, check=True)
    assert out.stdout.strip() == "[]"
