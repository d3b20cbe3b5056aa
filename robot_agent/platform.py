"""The five things the framework needs from a robot platform (seed 3.2), behind one interface.

Velocity control, the static map, the pose, the velocity and the battery state
(plus the range scan and the docked flag the world also reports). The agent
talks only to ``Platform``; ``ZenohWorldPlatform`` is the first implementation,
fed by the robot's single inbox, so a real-robot adapter can replace it later.
"""

from __future__ import annotations

import abc
import math

from protocol import keys
from protocol.messages import (
    ErrorReply,
    MapRequest,
    OccupancyGrid,
    Pose,
    RangeScan,
    RegistrationReply,
    RobotRegistration,
    RobotState,
    Twist,
    VelocityCommand,
)
from protocol.transport import Node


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


class ZenohWorldPlatform(Platform):
    """The btfleet world over Zenoh: registers a body, then mirrors the latest ``RobotState``."""

    def __init__(self, node: Node, registration: RobotRegistration, timeout: float = 10.0) -> None:
        self.node = node
        self.registration = registration
        self.state: RobotState | None = None
        self._seq = 0
        self.spawn = self._register(timeout)
        self._map: OccupancyGrid | None = None
        self._timeout = timeout
        node.subscribe(node.keys.key(keys.ROBOT_STATE, keys.WORLD_ID, registration.robot))

    def _register(self, timeout: float) -> Pose:
        answers = self.node.query(keys.REGISTER, keys.WORLD_ID, self.registration, timeout=timeout)
        for answer in answers:
            if isinstance(answer, RegistrationReply) and answer.accepted and answer.spawn is not None:
                return answer.spawn
            if isinstance(answer, RegistrationReply):
                raise PlatformError(f"world refused robot {self.registration.robot}: {answer.error} {answer.field}")
            if isinstance(answer, ErrorReply):
                raise PlatformError(f"world registration failed: {answer.error}")
        raise PlatformError(f"no world answered the registration of {self.registration.robot} within {timeout} s")

    def on_state(self, state: RobotState) -> None:
        """Called by the agent's main loop for every RobotState it drains from the inbox."""
        if self.state is None or state.stamp >= self.state.stamp:
            self.state = state

    def send_velocity(self, v: float, w: float) -> None:
        if not (math.isfinite(v) and math.isfinite(w)):
            raise PlatformError(f"refusing non-finite velocity command v={v} w={w}")
        self._seq += 1
        stamp = self.state.stamp if self.state else 0.0
        cmd = VelocityCommand(robot=self.registration.robot, v=v, w=w, stamp=stamp, seq=self._seq)
        self.node.publish(keys.CMD_VEL, cmd)

    def static_map(self) -> OccupancyGrid:
        if self._map is None:
            for answer in self.node.query(keys.MAP, keys.WORLD_ID, MapRequest(), timeout=self._timeout):
                if isinstance(answer, OccupancyGrid):
                    self._map = answer
                    break
            else:
                raise PlatformError("the world served no map")
        return self._map

    def _require_state(self) -> RobotState:
        if self.state is None:
            raise PlatformError("no RobotState received from the world yet")
        return self.state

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
        return self.state is not None and self.state.immobile
