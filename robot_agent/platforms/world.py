"""A body of btfleet's pymunk world as the robot's platform, over btfleet's own keys.

The world registers the robot, serves its map, and streams its ``RobotState``; velocity commands go back
on the robot's own key. It is fed by the robot's single inbox.
"""

from __future__ import annotations

import time

import msgspec

from protocol import keys
from protocol.messages import (
    ErrorReply,
    MapRequest,
    OccupancyGrid,
    Pose,
    RegistrationReply,
    RobotRegistration,
    RobotResume,
    RobotState,
    VelocityCommand,
)
from protocol.transport import Node
from robot_agent.platforms.base import PlatformError, StatePlatform, check_velocity


class ZenohWorldPlatform(StatePlatform):
    """The btfleet world over Zenoh: registers a body, then mirrors the latest ``RobotState``."""

    def __init__(self, node: Node, registration: RobotRegistration, timeout: float = 10.0) -> None:
        self.node = node
        self.registration = registration
        self.state: RobotState | None = None
        self._seq = 0
        self._map: OccupancyGrid | None = None
        self._timeout = timeout
        self.spawn: Pose | None = None
        #: The incarnation of the world this body lives in (``RegistrationReply.epoch``).
        self.epoch = 0

    def connect(self) -> Pose:
        """Fetch the map, then register (in lockstep the world waits for a registered robot, so the slow
        part comes first) and subscribe to this robot's state. Returns the spawn pose."""
        self.static_map()
        # Subscribe first: in lockstep the world publishes the new robot's state right as it registers.
        self.node.subscribe(self.node.keys.key(keys.ROBOT_STATE, keys.WORLD_ID, self.registration.robot))
        self.spawn = self._register(self._timeout)
        return self.spawn

    def _ask(self, topic: keys.Topic, request, timeout: float) -> list:
        """Query the world, asking again while nobody answers: its queryables reach the router a moment
        after it starts (wall time bounds only this start-up wait, never a decision)."""
        deadline = time.monotonic() + timeout
        while True:
            answers = self.node.query(topic, keys.WORLD_ID, request, timeout=min(2.0, timeout))
            if answers or time.monotonic() > deadline:
                return answers
            time.sleep(0.05)

    def register(self) -> Pose:
        """Register the body only (a platform that reads the robot's state elsewhere, ``--ros-spawn``)."""
        self.spawn = self._register(self._timeout)
        return self.spawn

    def register_again(self, resume: RobotResume | None) -> Pose:
        """Register with a restarted world, asking it to respawn the body as it was (``resume``)."""
        self.spawn = self._register(self._timeout, msgspec.structs.replace(self.registration, resume=resume))
        return self.spawn

    def _register(self, timeout: float, registration: RobotRegistration | None = None) -> Pose:
        answers = self._ask(keys.REGISTER, registration or self.registration, timeout)
        for answer in answers:
            if isinstance(answer, RegistrationReply) and answer.accepted and answer.spawn is not None:
                self.epoch = answer.epoch
                return answer.spawn
            if isinstance(answer, RegistrationReply):
                raise PlatformError(f"world refused robot {self.registration.robot}: {answer.error}")
            if isinstance(answer, ErrorReply):
                raise PlatformError(f"world registration failed: {answer.error}")
        raise PlatformError(f"no world answered the registration of {self.registration.robot} within {timeout} s")

    def on_state(self, state: RobotState) -> None:
        """Called by the agent's main loop for every RobotState it drains from the inbox."""
        if self.state is None or state.stamp >= self.state.stamp:
            self.state = state

    def send_velocity(self, v: float, w: float) -> None:
        check_velocity(v, w)
        self._seq += 1
        stamp = self.state.stamp if self.state else 0.0
        cmd = VelocityCommand(robot=self.registration.robot, v=v, w=w, stamp=stamp, seq=self._seq)
        self.node.publish(keys.CMD_VEL, cmd)

    def static_map(self) -> OccupancyGrid:
        if self._map is None:
            for answer in self._ask(keys.MAP, MapRequest(), self._timeout):
                if isinstance(answer, OccupancyGrid):
                    self._map = answer
                    break
            else:
                raise PlatformError(f"the world served no map within {self._timeout} s")
        return self._map

    def _no_state(self) -> str:
        return "no RobotState received from the world yet"

    def odometer_m(self) -> float:
        return self.state.odometer_m if self.state is not None else 0.0
