"""Robot platforms: what a robot process drives (``base.Platform``), one module per kind of robot."""

from robot_agent.platforms.base import Platform, PlatformError

__all__ = ["Platform", "PlatformError", "make_platform"]


def make_platform(config, node, registration, clock):
    """The platform ``config.platform`` names: ``world`` (btfleet's pymunk world) or ``ros2`` (a ROS 2 robot over
    rmw_zenoh; only then are ROS 2's modules and rosbags imported). ``clock()`` is the latest world Clock."""
    if config.platform == "ros2":
        from robot_agent.platforms.ros2 import Ros2Platform

        return Ros2Platform(node, registration, config.connect_timeout_s, config.ros2, clock)
    from robot_agent.platforms.world import ZenohWorldPlatform

    return ZenohWorldPlatform(node, registration, config.connect_timeout_s)
