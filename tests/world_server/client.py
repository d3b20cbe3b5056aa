"""A test robot: a real Zenoh client that registers with the world and drives it step by step.

It speaks as ``robot/<id>`` (so the world accepts its commands), declares its liveliness token, and
hears everything the world says on one wildcard subscriber, so a step's RobotState always precedes its
Clock. ``step(v, w)`` follows the lockstep rule: wait for the next Clock, read that step's state,
publish the command, then StepDone.
"""

from __future__ import annotations

import time

from protocol import keys
from protocol.messages import (
    Clock,
    MapRequest,
    OccupancyGrid,
    RegistrationReply,
    RobotRegistration,
    RobotState,
    StepDone,
    VelocityCommand,
    WorldEvent,
    WorldMetrics,
    WorldSnapshot,
)
from protocol.transport import Node, TransportSettings
from tests.listen import envelopes, poll_until


class WorldClient:
    def __init__(self, endpoint: str, fleet: str, robot_id: str = "r1", alive: bool = True) -> None:
        self.id = robot_id
        self.node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "robot", robot_id)
        self.node.subscribe(f"{self.node.keys.namespace}/world/{keys.WORLD_ID}/**")
        if alive:
            self.node.declare_alive()
        self.clock: Clock | None = None
        self.states: dict[int, RobotState] = {}
        self.latest: RobotState | None = None
        self.events: list[WorldEvent] = []
        self.snapshots: list[WorldSnapshot] = []
        self.metrics: WorldMetrics | None = None
        self.others: dict[str, RobotState] = {}
        self.done_step = -1
        self.seq = 0

    def close(self) -> None:
        self.node.close()

    # Receiving ---------------------------------------------------------------------------------------------------
    def poll(self, timeout: float = 0.0) -> None:
        for item in envelopes(self.node, timeout):
            msg = item.msg
            if isinstance(msg, Clock):
                # a restarted world (higher epoch) starts its clock again
                if self.clock is None or msg.epoch > self.clock.epoch or msg.step >= self.clock.step:
                    self.clock = msg
            elif isinstance(msg, RobotState):
                if msg.robot == self.id:
                    self.states[msg.step] = msg
                    self.latest = msg
                else:
                    self.others[msg.robot] = msg
            elif isinstance(msg, WorldEvent):
                self.events.append(msg)
            elif isinstance(msg, WorldSnapshot):
                self.snapshots.append(msg)
            elif isinstance(msg, WorldMetrics):
                self.metrics = msg

    def wait(self, predicate, timeout: float = 10.0, what: str = "condition"):
        return poll_until(self.poll, predicate, timeout, what, 0.01, who=self.id)

    # Asking ------------------------------------------------------------------------------------------------------
    def ask(self, topic: keys.Topic, request, timeout: float = 10.0):
        """Query the world, asking again while no answer comes (its queryable reaches the router a little
        after the world says it is ready)."""
        deadline = time.monotonic() + timeout
        while True:
            answers = self.node.query(topic, keys.WORLD_ID, request, 2.0)
            if answers or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert len(answers) == 1, f"expected one answer to {topic.name}, got {answers}"
        return answers[0]

    def register(self, **fields) -> RegistrationReply:
        return self.ask(keys.REGISTER, RobotRegistration(robot=self.id, **fields))

    def get_map(self, include_grid: bool = True) -> OccupancyGrid:
        answer = self.ask(keys.MAP, MapRequest(include_grid=include_grid))
        assert isinstance(answer, OccupancyGrid), answer
        return answer

    # Driving -----------------------------------------------------------------------------------------------------
    def command(self, v: float, w: float) -> None:
        self.seq += 1
        stamp = self.clock.t if self.clock else 0.0
        self.node.publish(keys.CMD_VEL, VelocityCommand(robot=self.id, v=v, w=w, stamp=stamp, seq=self.seq))

    def await_step(self, timeout: float = 10.0) -> RobotState:
        """Wait for a Clock newer than the last step reported done and this robot's state of that step."""

        def ready():
            c = self.clock
            return c is not None and c.step > self.done_step and c.step in self.states

        self.wait(ready, timeout, f"clock after step {self.done_step} and its state")
        return self.states[self.clock.step]

    def finish_step(self) -> None:
        step = self.clock.step
        self.node.publish(keys.STEP_DONE, StepDone(participant=self.id, role="robot", step=step))
        self.done_step = step

    def step(self, v: float | None = None, w: float = 0.0) -> RobotState:
        """One lockstep step: read the state of step k, send (v, w) unless None, report done for k."""
        state = self.await_step()
        if v is not None:
            self.command(v, w)
        self.finish_step()
        return state

    def drive(self, v: float | None, w: float, steps: int) -> RobotState:
        for _ in range(steps):
            self.step(v, w)
        return self.await_step()
