"""The world process's main loop: one Inbox, the MAP and REGISTER queryables, commands in, states out.

Zenoh callbacks only enqueue. The loop drains the inbox, handles registrations, commands, StepDone and
liveliness changes, advances the world when the clock says so, then publishes per step: every robot's
``RobotState`` (at the state period), ``WorldEvent``s, a ``WorldSnapshot`` (at its period) and last the
``Clock``. At shutdown it publishes ``WorldMetrics`` and prints them as one JSON line.

A malformed or out-of-range command (undecodable, NaN, over the robot's limits, an unknown robot, a
robot commanding another) is dropped, logged with its reason, counted, and announced as a REJECTED
event; the world keeps running.
"""

from __future__ import annotations

import collections
import json
import logging
import math
import signal
import threading
import time
from dataclasses import dataclass

import msgspec

from protocol import keys
from protocol.codec import to_jsonable
from protocol.messages import (
    Clock,
    ClockMode,
    ErrorReply,
    ObstacleBrief,
    Pose,
    RegistrationReply,
    RobotBrief,
    RobotRegistration,
    RobotResume,
    RobotState,
    WorldEvent,
    WorldEventKind,
    WorldMetrics,
    WorldSnapshot,
)
from protocol.ros2.names import RosSample
from protocol.transport import Envelope, LivelinessChange, Node, TransportSettings
from world_server import states

from .bodies import RobotSpec
from .clock import FreeClock, Lockstep
from .grid import to_occupancy_grid
from .identity import Owners
from .world import World

log = logging.getLogger("btfleet.world")
#: Wall seconds between repeats of a pending lockstep Clock (for late or lossy listeners).
CLOCK_REPEAT_S = 0.5
#: Log the first this-many rejections of each reason, then every hundredth.
LOG_FIRST = 10


@dataclass
class ServerOptions:
    lockstep: bool = False
    speed: float = 1.0
    expect: int = 0
    max_steps: int = 0
    duration: float = 0.0
    #: This process's incarnation (``Clock.epoch``); 0 takes the wall clock in microseconds, so a
    #: restarted world has a higher one. It identifies the process and is never a decision input.
    epoch: int = 0
    #: Also speak ROS 2 over rmw_zenoh in this ROS domain (``world_server.ros2``).
    ros2: bool = False
    ros_domain: int = 0


class WorldServer:
    """One world process: ``WorldServer(world, settings, fleet, options).run(stop)``."""

    def __init__(self, world: World, settings: TransportSettings, fleet: str, options: ServerOptions) -> None:
        self.world, self.options = world, options
        self.node = Node(settings, fleet, "world", keys.WORLD_ID)
        self.lockstep = Lockstep(options.expect, world.params.world.lockstep_timeout) if options.lockstep else None
        self.rejected: collections.Counter[str] = collections.Counter()
        self._decode_seen: dict[str, int] = {}
        self.commands: collections.Counter[str] = collections.Counter()
        self.cpu_ns = 0
        self._next_state_t = 0.0
        self._next_snapshot_t = 0.0
        self._last_clock_wall = 0.0
        self._maps = {True: to_occupancy_grid(world.map, True), False: to_occupancy_grid(world.map, False)}
        self._declared: list = []
        self.epoch = options.epoch or time.time_ns() // 1000
        self.free: FreeClock | None = None
        #: Robots registered without ``resume`` (a world that simulated one from scratch keeps its own time).
        self._fresh = 0
        #: Wall time the world took over a restarted fleet's time (docs/reliability.md, "World restart").
        self._resumed_at: float | None = None
        self._alive_robots: set[str] = set()
        #: The process that owns each robot id: a second live one with the same id is refused.
        self.owners = Owners(lambda robot: robot in self._alive_robots)
        self.ros2 = None

    # Zenoh set-up ------------------------------------------------------------------------------------------------
    def open(self) -> None:
        node, k = self.node, self.node.keys
        node.serve(keys.MAP)
        node.serve(keys.REGISTER)
        inbox = node.inbox

        def commands_and_done(sample) -> None:
            # One subscriber for a robot's cmd_vel and step_done keeps their order (lockstep relies on it).
            if str(sample.key_expr).endswith(("/cmd_vel", "/step_done")):
                inbox.on_sample(sample)

        robot_topics = f"{k.namespace}/robot/*/*"
        self._declared.append(node.session.declare_subscriber(robot_topics, commands_and_done))
        node.subscribe(k.any_speaker(keys.STEP_DONE, role="station"))
        node.subscribe(k.any_speaker(keys.STEP_DONE, role="client"))
        node.watch_liveliness("robot")
        node.watch_liveliness("station")
        node.declare_alive()
        if self.options.ros2:
            from .ros2 import WorldRos2  # rosbags only in a world that speaks ROS 2

            period = self.world.params.world.state_period or self.world.dt
            self.ros2 = WorldRos2(node.session, self.options.ros_domain, inbox.put, self._maps[True], time.time_ns(),
                                  period)  # fmt: skip

    def close(self) -> None:
        if self.ros2 is not None:
            self.ros2.close()
        for item in self._declared:
            try:
                item.undeclare()
            except Exception:
                pass
        self.node.close()

    # Main loop ---------------------------------------------------------------------------------------------------
    def run(self, stop: threading.Event) -> WorldMetrics:
        opts, world = self.options, self.world
        self.free = None if self.lockstep else FreeClock(world.dt, opts.speed, time.monotonic())
        self._publish_step_outputs([])
        print(
            f"world ready fleet={self.node.keys.fleet} map={world.map.name} "
            f"mode={'lockstep' if self.lockstep else 'free'} dt={world.dt:g} obstacles={len(world.crowd)}",
            flush=True,
        )
        while not stop.is_set() and not self._finished():
            if self.free is not None:
                wait = self.free.wait(world.steps + 1, time.monotonic())
                if wait > 0:
                    self.node.inbox.wait(min(wait, 0.2))
                    self._handle(self.node.inbox.drain())
                    continue
                self._handle(self.node.inbox.drain())
            else:
                self._handle(self.node.inbox.drain())
                if not self._lockstep_ready():
                    self.node.inbox.wait(0.05)
                    continue
            self._advance()
        metrics = self.metrics()
        self.node.publish(keys.WORLD_METRICS, metrics)
        print("world metrics " + json.dumps(to_jsonable(metrics), separators=(",", ":")), flush=True)
        return metrics

    def _finished(self) -> bool:
        opts = self.options
        if opts.max_steps and self.world.steps >= opts.max_steps:
            return True
        return bool(opts.duration and self.world.t >= opts.duration - 1e-9)

    def _lockstep_ready(self) -> bool:
        step, now = self.world.steps, time.monotonic()
        if self._resumed_at is not None and not self.lockstep.quorum:
            self._resumed_quorum(now)
        if self.lockstep.ready(step):
            return True
        for m in self.lockstep.evict_silent(step, now):
            log.warning("lockstep: evicted %s %s, silent for %.1f s at step %d", m.role, m.id, now - m.heard, step)
        if now - self._last_clock_wall > CLOCK_REPEAT_S:
            self._publish_clock()
        return False

    def _resumed_quorum(self, now: float) -> None:
        """A restarted world's ``--expect`` counts robots that may be gone: once resumed, it waits only for
        the robots whose liveliness token is there to register again (at most ``timeout`` wall seconds)."""
        missing = sorted(self._alive_robots - set(self.world.by_id))
        if missing and now - self._resumed_at <= self.lockstep.timeout:
            return
        self.lockstep.quorum = True
        log.info("lockstep: resuming at step %d%s", self.world.steps,
                 f" without {', '.join(missing)} (not registered again)" if missing else "")  # fmt: skip

    def _advance(self) -> None:
        t0 = time.thread_time_ns()
        events = self.world.step()
        self.cpu_ns += time.thread_time_ns() - t0
        self._publish_step_outputs(events)

    # Publishing --------------------------------------------------------------------------------------------------
    def _publish_step_outputs(self, events) -> None:
        world, p = self.world, self.world.params.world
        t = world.t
        for event in events:
            self._event(WorldEventKind(event.kind), event.robot, event.other, event.detail)
        if t >= self._next_state_t - 1e-9:
            columns = self._columns()
            for robot in world.robots:
                state = self.robot_state(robot.index, columns)
                self.node.publish(keys.ROBOT_STATE, state, subject=robot.spec.id)
                if self.ros2 is not None:
                    self.ros2.publish_state(state)
            self._next_state_t = t + p.state_period
        if t >= self._next_snapshot_t - 1e-9:
            self.node.publish(keys.SNAPSHOT, self.snapshot())
            self._next_snapshot_t = t + p.snapshot_period
        if self.ros2 is not None:
            self.ros2.publish_clock(t)
        self._publish_clock()

    def _publish_clock(self) -> None:
        world = self.world
        mode = ClockMode.LOCKSTEP if self.lockstep else ClockMode.FREE
        speed = 1.0 if self.lockstep else self.options.speed
        robots = self.lockstep.robots() if self.lockstep else []
        # Lockstep, until every expected participant is there: a roll call, answered without acting (a
        # robot's first state would show only the robots registered before it).
        running = self.lockstep is None or self.lockstep.quorum
        clock = Clock(t=world.t, step=world.steps, dt=world.dt, mode=mode, speed=speed, running=running,
                      epoch=self.epoch, robots=robots)  # fmt: skip
        self.node.publish(keys.CLOCK, clock)
        self._last_clock_wall = time.monotonic()

    def _columns(self) -> tuple[list, ...]:
        return states.columns(self.world)

    def robot_state(self, i: int, columns: tuple[list, ...] | None = None) -> RobotState:
        return states.robot_state(self.world, i, columns)

    def snapshot(self) -> WorldSnapshot:
        world = self.world
        robots = [
            RobotBrief(
                id=r.spec.id,
                x=float(world.pose[r.index, 0]),
                y=float(world.pose[r.index, 1]),
                theta=math.remainder(float(world.pose[r.index, 2]), math.tau),
                battery_pct=float(world.battery.pct[r.index]),
                docked=bool(world.docked[r.index]),
            )
            for r in world.robots
        ]
        crowd = world.crowd
        obstacles = [
            ObstacleBrief(id=oid, x=float(xy[0]), y=float(xy[1]), radius=float(crowd.radius[i]))
            for i, (oid, xy) in enumerate(zip(crowd.ids, world.obstacle_xy, strict=True))
        ]
        return WorldSnapshot(
            t=world.t, step=world.steps, robots=robots, obstacles=obstacles, stations=self._maps[False].stations
        )

    def _event(self, kind: WorldEventKind, robot: str | None, other: str = "", detail: str = "") -> None:
        self.node.publish(
            keys.WORLD_EVENT, WorldEvent(t=self.world.t, kind=kind, robot=robot, other=other, detail=detail)
        )

    def metrics(self) -> WorldMetrics:
        world = self.world
        robots = {}
        for r in world.robots:
            i = r.index
            robots[r.spec.id] = {
                "odometer_m": float(world.odometer[i]),
                "battery_pct": float(world.battery.pct[i]),
                "energy_drawn_wh": float(world.battery.drawn_j[i] / 3600.0),
                "energy_charged_wh": float(world.battery.charged_j[i] / 3600.0),
                "collisions_wall": float(r.collisions["wall"]),
                "collisions_robot": float(r.collisions["robot"]),
                "collisions_obstacle": float(r.collisions["obstacle"]),
                "collisions_obstacle_moving": float(r.collisions["obstacle_moving"]),
                "collisions_obstacle_stopped": float(r.collisions["obstacle_stopped"]),
                "commands": float(self.commands[r.spec.id]),
            }
        steps = world.steps
        return WorldMetrics(
            t=world.t,
            steps=steps,
            robots=robots,
            rejected_commands=self.rejected_total,
            step_cpu_ms_mean=self.cpu_ns / 1e6 / steps if steps else 0.0,
        )

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    # Handling ----------------------------------------------------------------------------------------------------
    def _handle(self, items) -> None:
        for item in items:
            if isinstance(item, LivelinessChange):
                self._liveliness(item)
            elif isinstance(item, RosSample):
                self._ros_command(item)
            elif item.query is not None:
                self._query(item)
            elif item.parts.topic is keys.CMD_VEL:
                self._command(item)
            elif item.parts.topic is keys.STEP_DONE:
                self._step_done(item)
        self._count_decode_failures()

    def _count_decode_failures(self) -> None:
        for where, count in list(self.node.inbox.rejected.items()):
            for _ in range(count - self._decode_seen.get(where, 0)):
                self._reject(None, "undecodable", f"undecodable message ({where}): malformed, NaN/inf or out of range")
            self._decode_seen[where] = count

    def _reject(self, robot: str | None, kind: str, reason: str) -> None:
        self.rejected[kind] += 1
        n = self.rejected[kind]
        if n <= LOG_FIRST or n % 100 == 0:
            log.warning("rejected command%s: %s (%d %s so far)", f" for {robot}" if robot else "", reason, n, kind)
        self._event(WorldEventKind.REJECTED, robot, detail=reason)

    def _command(self, env: Envelope) -> None:
        msg, speaker = env.msg, env.parts.speaker
        if msg.robot != speaker:
            self._reject(speaker, "impersonation", f"speaker {speaker!r} may not command robot {msg.robot!r}")
            return
        kind, reason = self.world.command(msg.robot, msg.v, msg.w)
        if kind:
            self._reject(msg.robot, kind, reason)
            return
        self.commands[msg.robot] += 1
        self.world.by_id[msg.robot].last_seq = msg.seq
        self.owners.heard(msg.robot)

    def _ros_command(self, sample: RosSample) -> None:
        """A ROS 2 cmd_vel: refused like a btfleet command when it is of the wrong type, malformed or out of range."""
        try:
            robot, v, w = self.ros2.command(sample)
        except ValueError as exc:  # RosInputError
            self._reject(sample.tag, f"ros2 {getattr(exc, 'kind', 'input')}", f"ROS 2 cmd_vel: {exc}")
            return
        kind, reason = self.world.command(robot, v, w)
        if kind:
            self._reject(robot, kind, reason)
            return
        self.commands[robot] += 1

    def _step_done(self, env: Envelope) -> None:
        if self.lockstep is None:
            return
        role, speaker = env.parts.role, env.parts.speaker
        if self.lockstep.done(role, speaker, env.msg.step, time.monotonic()):
            log.info("lockstep: %s %s joined by StepDone at step %d", role, speaker, self.world.steps)

    def _liveliness(self, change: LivelinessChange) -> None:
        if change.role == "robot":
            (self._alive_robots.add if change.alive else self._alive_robots.discard)(change.id)
        if self.lockstep is None:
            return
        if not change.alive and self.lockstep.leave(change.role, change.id):
            log.info("lockstep: %s %s left (liveliness token gone)", change.role, change.id)
        elif change.alive and change.role == "station" and self.lockstep.join("station", change.id, *self._now()):
            log.info("lockstep: station %s joined at step %d", change.id, self.world.steps)
            self._publish_clock()

    def _now(self) -> tuple[int, float]:
        return self.world.steps, time.monotonic()

    def _query(self, env: Envelope) -> None:
        topic = env.parts.topic
        if topic is keys.MAP:
            self.node.reply(env, self._maps[bool(env.msg.include_grid)])
        elif topic is keys.REGISTER:
            self.node.reply(env, self._register(env.msg))
        else:
            self.node.reply(env, ErrorReply(error=f"the world does not answer {topic.name!r}"))

    def _register(self, msg: RobotRegistration) -> RegistrationReply:
        world = self.world
        taken = self.owners.refusal(msg.robot, msg.instance)
        if taken:
            self._reject(msg.robot, "duplicate id", taken)  # counted like every refused input
            return RegistrationReply(robot=msg.robot, accepted=False, error=taken, field="robot")
        self.owners.registered(msg.robot, msg.instance)
        robot = world.by_id.get(msg.robot)
        if robot is None:
            resume = msg.resume if msg.resume is not None and msg.resume.epoch != self.epoch else None
            spec = RobotSpec(msg.robot, msg.radius_m, msg.mass_kg, msg.max_v, msg.max_w, msg.max_acc)
            pose = None if msg.spawn is None else (msg.spawn.x, msg.spawn.y, msg.spawn.theta)
            battery = msg.initial_battery_pct
            if resume is not None:
                self._resume_time(msg.robot, resume)
                if resume.pose is not None:
                    at = (resume.pose.x, resume.pose.y, resume.pose.theta)
                    pose = world.free_near(at, msg.radius_m) or at
                if resume.battery_pct is not None:
                    battery = resume.battery_pct
            try:
                robot = world.add_robot(spec, pose, msg.battery_capacity_wh, msg.battery_health, battery)
            except ValueError as exc:
                log.warning("registration of %s refused: %s", msg.robot, exc)
                return RegistrationReply(robot=msg.robot, accepted=False, error=str(exc), field="spawn")
            if resume is None:
                self._fresh += 1
            else:
                world.odometer[robot.index] = resume.odometer_m
                robot.collisions.update(msgspec.structs.asdict(resume.collisions))
            log.info("registered %s at (%.2f, %.2f)%s", msg.robot, *world.pose[robot.index, :2],
                     " (again, after a world restart)" if resume else "")  # fmt: skip
            self._event(WorldEventKind.REGISTERED, msg.robot, detail=f"radius {msg.radius_m:g} m, max_v {msg.max_v:g}")
            if self.ros2 is not None:
                self.ros2.add_robot(msg.robot)
        if self.lockstep is not None and self.lockstep.join("robot", msg.robot, *self._now()):
            self.node.publish(keys.ROBOT_STATE, self.robot_state(robot.index), subject=msg.robot)
            self._publish_clock()
        x, y, th = world.pose[robot.index]
        spawn = Pose(x=float(x), y=float(y), theta=float(th))
        return RegistrationReply(robot=msg.robot, accepted=True, spawn=spawn, epoch=self.epoch)

    def _resume_time(self, robot: str, resume: RobotResume) -> None:
        """Take over a restarted fleet's time: step after the last one ``robot`` saw (only ever forward,
        and never in a world that already simulates robots registered from scratch)."""
        world = self.world
        if self._fresh or resume.step + 1 <= world.steps:
            return
        if abs(resume.t - resume.step * world.dt) > world.dt:
            log.warning("resume of %s: t=%g s at step %d does not match dt %g", robot, resume.t, resume.step, world.dt)
        world.steps = resume.step + 1
        log.warning("world restart: resuming at step %d (t=%.2f s) after %s's last step (epoch %d -> %d)",
                    world.steps, world.t, robot, resume.epoch, self.epoch)  # fmt: skip
        self._next_state_t = self._next_snapshot_t = 0.0
        if self.free is not None:
            self.free.rebase(world.steps, time.monotonic())
        if self._resumed_at is None:
            self._resumed_at = time.monotonic()


def serve(world: World, settings: TransportSettings, fleet: str, options: ServerOptions) -> WorldMetrics:
    """Run a world server until SIGINT/SIGTERM or its step/duration limit; return its metrics."""
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    server = WorldServer(world, settings, fleet, options)
    server.open()
    try:
        return server.run(stop)
    finally:
        server.close()
