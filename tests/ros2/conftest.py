"""Fixtures for the ROS 2 tests: .msg definitions written from rosbags (the SDK stays offline), the SDK peer."""

from __future__ import annotations

import pytest

from protocol.ros2 import messages
from tests.ros2.sdk import RosPeer, write_msg_files
from tests.world_server.client import WorldClient


@pytest.fixture(scope="session")
def msg_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("ros2_msgs")
    write_msg_files(root, messages.TYPES)
    return root


@pytest.fixture
def ros_peer(router_endpoint, msg_dir, monkeypatch):
    """zenoh-ros2-sdk on this test's router; it must never reach for the network."""
    import zenoh_ros2_sdk._cache as cache

    def offline(*args, **kwargs):
        raise AssertionError(f"zenoh-ros2-sdk tried to clone message definitions: {args}")

    monkeypatch.setattr(cache, "clone_to_cache", offline)
    monkeypatch.setattr("zenoh_ros2_sdk.message_registry.clone_to_cache", offline)
    peer = RosPeer(router_endpoint, msg_dir)
    yield peer
    peer.close()


@pytest.fixture
def robots(router_endpoint, fleet):
    """btfleet test robots (``WorldClient``: registration and the world's states over btfleet's keys)."""
    made: list[WorldClient] = []

    def make(robot_id: str = "r1") -> WorldClient:
        made.append(WorldClient(router_endpoint, fleet, robot_id))
        return made[-1]

    yield make
    for client in made:
        client.close()
