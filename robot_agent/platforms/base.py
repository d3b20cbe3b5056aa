"""The five things the framework needs from a robot platform (seed 3.2), behind one interface.

Velocity control, the static map, the pose, the velocity and the battery state (plus the range scan and
the docked flag the world also reports). The agent talks only to ``Platform``; ``platforms.world`` drives
a body of btfleet's own pymunk world, and other platforms (ROS 2) drive real robots.
"""

from __future__ import annotations

import abc

from protocol.messages import (
    OccupancyGrid,
    Pose,
    RangeScan,
    Twist,
)


class PlatformError(RuntimeError):
    """The platform refused or could not provide what the agent needs."""


class Platform(abc.ABC):
    """What the agent may ask of the robot it runs on."""

    @abc.abstractmethod
    def send_velocity(self, v: float, w: float) -> None: ...

    @abc.abstractmethod
    def static_map(self) -> OccupancyGrid: ...

    @abc.abstractmethod
    def pose(self) -> Pose: ...

    @abc.abstractmethod
    def velocity(self) -> Twist: ...

    @abc.abstractmethod
    def battery_pct(self) -> float: ...

    @abc.abstractmethod
    def scan(self) -> RangeScan: ...

    @abc.abstractmethod
    def docked(self) -> bool: ...

    def immobile(self) -> bool:
        return False

    def odometer_m(self) -> float:
        """Distance driven so far, for average speeds; 0 when the platform cannot tell."""
        return 0.0
