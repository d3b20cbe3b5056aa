"""The five things the framework needs from a robot platform (seed 3.2), behind one interface.

Velocity control, the static map, the pose, the velocity and the battery state (plus the range scan and
the docked flag the world also reports). The agent talks only to ``Platform``; ``platforms.world`` drives
a body of btfleet's own pymunk world, and other platforms (ROS 2) drive real robots. Both mirror their
robot in one latest ``RobotState`` (``StatePlatform``), so the readings are written once, here.
"""

from __future__ import annotations

import abc
import math

from protocol.messages import (
    OccupancyGrid,
    Pose,
    RangeScan,
    RobotResume,
    RobotState,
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


def check_velocity(v: float, w: float) -> None:
    """Refuse a non-finite command before it reaches a motor."""
    if not (math.isfinite(v) and math.isfinite(w)):
        raise PlatformError(f"refusing non-finite velocity command v={v} w={w}")


class StatePlatform(Platform):
    """A platform that mirrors its robot in the latest ``RobotState`` (``state``, None before the first).

    Besides the readings, the agent starts it (``connect``, returning the spawn pose), registers it again
    with a restarted world (``register_again``), and hands it the world's RobotStates (``on_state``);
    ``spawn`` and ``epoch`` (the world's incarnation, ``RegistrationReply.epoch``) say where it stands.
    """

    state: RobotState | None
    spawn: Pose | None = None
    epoch: int = 0

    @abc.abstractmethod
    def connect(self) -> Pose: ...

    @abc.abstractmethod
    def register_again(self, resume: RobotResume | None) -> Pose: ...

    @abc.abstractmethod
    def on_state(self, state: RobotState) -> None: ...

    @abc.abstractmethod
    def _no_state(self) -> str:
        """Why there is no state yet, for the error."""

    def _require_state(self) -> RobotState:
        state = self.state
        if state is None:
            raise PlatformError(self._no_state())
        return state

    def pose(self) -> Pose:
        return self._require_state().pose

    def velocity(self) -> Twist:
        return self._require_state().velocity

    def battery_pct(self) -> float:
        return self._require_state().battery_pct

    def scan(self) -> RangeScan:
        return self._require_state().scan

    def docked(self) -> bool:
        return self._require_state().docked

    def immobile(self) -> bool:
        state = self.state
        return state is not None and state.immobile
