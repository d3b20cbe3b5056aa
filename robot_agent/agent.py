"""The robot process: one main loop that drains the inbox, ticks the behavior tree once per clock step
and publishes.

Per world clock step: read this step's ``RobotState`` into the platform, tick the tree (its leaves ask
the skills and checks; the skills' decisions are applied by ``Commitment``), answer what the tree did not
negotiate, send the velocity command, publish the tree's status changes (and, when they changed, the
planned path and the blackboard) and, in lockstep, ``StepDone`` after everything else of the step
(``protocol.lockstep.Participant``). Zenoh callbacks only enqueue; every decision reads simulated time
from the world's ``Clock``. Malformed messages are logged, counted and dropped by the inbox; a message
that breaks a handler is logged and counted too, and the robot carries on (``robot_agent.dispatch``).

The rest of the robot, by concern: ``context`` (what skills read), ``decisions`` (what they return),
``commitment`` (applying them), ``checks`` (Perception, CanContinue, CanReturn), ``publishing``.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import os
import threading
import time
from pathlib import Path

import msgspec

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.lockstep import Participant, Roster, StepGate
from protocol.messages import BtTreeRequest, Clock, ClockMode, RobotRegistration, RobotResume
from protocol.transport import Envelope, LivelinessChange, Node, TransportSettings
from robot_agent.config import RobotConfig

from . import leaves, memory, trees
from .approach import approaches
from .bidder import Bidder
from .bt import Blackboard
from .bt.builder import load_tree
from .bt.observers import bt_tree_message
from .checks import Checks
from .commitment import Commitment
from .context import RobotFacts
from .dispatch import Dispatcher
from .driver import Driver, Steering
from .executor import Executor
from .help import HelpSignal
from .motion import MotionLimits
from .neighbours import IDLE_PRIORITY, WAITING_PRIORITY, IntentSender, Neighbour, Neighbours
from .platforms import PlatformError, make_platform
from .publishing import Publisher
from .recharge import Recharger
from .robot_cid import RobotCID
from .skills import Skills
from .transfer import Transfer
from .yielding import Ground, StandAside

log = logging.getLogger("btfleet.robot")

#: Wall seconds to wait for this step's state before stepping without it (a lost message, never a decision).
_STATE_WAIT_S = 10.0


class RobotTransport(TransportSettings):
    """The robot's Zenoh settings: the given ones without shared memory.

    With it on, every robot maps the 16 MB segment its peers publish from and counts all of it in its
    resident set (16 of a robot's ~80 MB); a robot's messages are a few hundred bytes, which the
    loopback socket carries as fast.
    """

    @classmethod
    def of(cls, settings: TransportSettings) -> RobotTransport:
        return cls(**{f.name: getattr(settings, f.name) for f in dataclasses.fields(TransportSettings)})

    def zenoh_config(self):
        cfg = super().zenoh_config()
        cfg.insert_json5("transport/shared_memory/enabled", "false")
        return cfg


class RobotAgent:
    """One robot: ``RobotAgent(config, settings).start()`` then ``run(stop)``."""

    def __init__(self, config: RobotConfig, settings: TransportSettings) -> None:
        self.cfg = config
        self.id = config.id
        self.node = Node(RobotTransport.of(settings), config.fleet, "robot", config.id)
        registration = RobotRegistration(
            robot=config.id,
            radius_m=config.radius,
            max_v=config.max_v,
            max_w=config.max_w,
            max_acc=config.max_acc,
            capabilities=list(config.capabilities),
            spawn=config.spawn,
            battery_capacity_wh=config.battery_capacity_wh,
            battery_health=config.battery_health,
            initial_battery_pct=config.initial_battery_pct,
            instance=f"{os.getpid()}-{time.time_ns()}",  # this process: the world refuses a second live r1
        )
        self.platform = make_platform(config, self.node, registration, lambda: self.clock)
        self.limits = MotionLimits(max_v=config.max_v, max_w=config.max_w, max_acc=config.max_acc, radius=config.radius)
        self.facts = RobotFacts(id=config.id, body=self.platform)
        self.clock: Clock | None = None
        #: The StepDone reports of this lockstep participant (and its Keep-alives during long steps).
        self.participant = Participant(self.node, config.id, "robot")
        #: Lockstep: inputs wait here until two steps after their stamp (protocol.lockstep).
        self.gate = StepGate()
        #: Robots joining, at steps that do not depend on timing in lockstep.
        self.roster = Roster()
        self.cmd_last = (0.0, 0.0)
        self._clock_wall = 0.0
        self._bids_trimmed = 0
        #: The epoch of a restarted world seen on the clock, until the robot has registered with it.
        self._new_epoch: int | None = None

    # Start-up ----------------------------------------------------------------------------------------
    def start(self) -> None:
        """Map -> planner, CID and tree, subscriptions, then registration (the world waits for us from then)."""
        from .planning import Planner

        cfg = self.cfg
        log.debug("RSS %.1f MB (peak %.1f) before the map", memory.rss_mb(), memory.peak_mb())
        grid = self.platform.static_map()
        log.debug("RSS %.1f MB (peak %.1f) with the map", memory.rss_mb(), memory.peak_mb())
        self.facts.map_stations = list(grid.stations)
        self.planner = Planner.from_occupancy_grid(grid, robot_radius=cfg.radius, margin=self.limits.plan_margin,
                                                   field_dir=cfg.field_cache)  # fmt: skip
        self.planner.warm()
        memory.trim()
        log.debug("RSS %.1f MB (peak %.1f) with the planner", memory.rss_mb(), memory.peak_mb())
        self.cid = RobotCID(
            self.planner,
            db=cfg.cid_db,
            arch=cfg.cid_arch,
            synthetic=cfg.synthetic_battery,
            capabilities=cfg.capabilities,
            default_speed=cfg.max_v,
            threshold=cfg.retrain_threshold,
            min_rows=cfg.retrain_min_rows,
            max_epochs=cfg.retrain_epochs,
            seed=cfg.seed,
        )
        self._assemble()
        tree_path = Path(cfg.tree) if cfg.tree else trees.path("robot")
        self.tree_xml = tree_path.read_text()
        registry = leaves.registry(self.skills, self.checks, self.facts, self.commitment.apply)
        self.tree = load_tree(tree_path, registry, clock=lambda: self.facts.now, blackboard=self.blackboard)
        self.tree.add_observer(self.publisher.status)
        log.debug("RSS %.1f MB (peak %.1f) with CID and tree", memory.rss_mb(), memory.peak_mb())
        self._subscribe()
        self.platform.connect()
        log.debug("RSS %.1f MB (peak %.1f) registered", memory.rss_mb(), memory.peak_mb())
        log.info("registered at (%.2f, %.2f); CID %s (%s, %d rows)", self.platform.spawn.x, self.platform.spawn.y,
                 cfg.cid_db, self.cid.slot.model.layout, self.cid.store.count())  # fmt: skip

    def _assemble(self) -> None:
        """The skills, each with its narrow interface, and the agent's parts that apply and publish."""
        f, cid, node, cfg = self.facts, self.cid, self.node, self.cfg
        self.driver = Driver(self.planner, self.limits)
        self.neighbours = Neighbours(self.id)
        self.intent = IntentSender(node, self.id, cfg.radius)
        self.driver.crowd = self._crowd
        self.steering = Steering(self.driver, f)
        free, straight = (lambda p: self.planner.is_free(p, dynamic=False),
                          lambda a, b: self.planner.path_clear([a, b], dynamic=False))  # fmt: skip
        self.aside = StandAside(self.limits, Ground(free, straight))
        self.steering.held = self.aside.holds
        self.blackboard = Blackboard()
        self.checks = Checks(f, cfg, cid, self.driver, self.blackboard)
        keep_alive = self.participant.keep_alive
        self.skills = Skills(
            bidder=Bidder(
                f,
                cid,
                node,
                speed=self.checks.gate_speed,
                route_leg=self.checks.route_leg,
                keep_alive=keep_alive,
                hold_s=cfg.award_hold_s,
            ),
            executor=Executor(f, cid, self.steering, node),
            transfer=Transfer(f, node),
            recharger=Recharger(f, cid, self.steering, node, keep_alive=keep_alive),
            help=HelpSignal(f, self.steering, node),
        )
        errors: collections.Counter[str] = collections.Counter()
        self.publisher = Publisher(node, f, cfg, cid, self.driver, self.blackboard, node.inbox.rejected, errors)
        self.commitment = Commitment(f, cfg.queue_depth, self.skills.executor, self.driver, self.checks,
                                     changed=lambda: self.publisher.info(force=True))  # fmt: skip
        self.dispatcher = Dispatcher(f, self.roster, self.skills, self.commitment, self.planner, errors,
                                     on_clock=self._on_clock, on_state=self.platform.on_state,
                                     serve_tree=self._serve_tree,
                                     station_moved=lambda: self.checks.forget("return"),
                                     on_intent=self.neighbours.on_intent)  # fmt: skip

    def _subscribe(self) -> None:
        n, k, me = self.node, self.node.keys, self.id
        n.subscribe(
            [
                k.key(keys.CLOCK, WORLD_ID),
                k.any_speaker(keys.ANNOUNCE, role="station"),
                k.any_speaker(keys.ANNOUNCE, role="robot"),
                k.any_speaker(keys.AWARD, subject=me, role="station"),
                k.any_speaker(keys.AWARD, subject=me, role="robot"),
                k.any_speaker(keys.BID, subject=me),
                k.any_speaker(keys.AWARD_ACK, subject=me),
                k.any_speaker(keys.TRANSFER, subject=me),
                k.any_speaker(keys.TRANSFER_ACK, subject=me),
                k.any_speaker(keys.TASK_STATUS, role="station"),
                k.any_speaker(keys.TASK_STATUS, role="robot"),
                k.any_speaker(keys.DOCK, subject=me),
                k.any_speaker(keys.STATION_INFO),
                k.any_speaker(keys.INTENT, role="robot"),
            ]
        )
        n.serve(keys.BT_TREE)
        n.watch_liveliness("robot")
        n.declare_alive()

    def close(self) -> None:
        try:
            if self.platform.spawn is not None:  # only a registered body is stopped: a refused one may be another's
                self.platform.send_velocity(0.0, 0.0)
        except Exception:  # the session may already be gone
            pass
        try:
            self.node.close()
        finally:
            if hasattr(self, "cid"):
                self.cid.close()

    # The loop ----------------------------------------------------------------------------------------
    def run(self, stop: threading.Event, max_steps: int | None = None) -> None:
        steps = 0
        while not stop.is_set():
            self.node.inbox.wait(0.02)
            for item in self.node.inbox.drain():
                if self._gated(item):
                    self.gate.hold(item)
                else:
                    self.dispatcher.dispatch(item)
            if self._new_epoch is not None:
                self._register_again()
            if self._step_ready():
                self._release_inputs()
                self.step()
                steps += 1
                if max_steps is not None and steps >= max_steps:
                    return

    def _gated(self, item) -> bool:
        """Everything but the world's clock and states, queries and liveliness waits for its step."""
        if isinstance(item, LivelinessChange) or item.query is not None or item.parts.role == "world":
            return False
        return self.clock is None or self.clock.mode == ClockMode.LOCKSTEP

    def _release_inputs(self) -> None:
        c = self.clock
        if c.mode == ClockMode.LOCKSTEP:
            self.facts.lag = self.gate.lag(c)
            ready = self.gate.release(c)
        else:
            self.facts.lag, ready = 0.0, self.gate.release_all()
        for item in ready:
            self.dispatcher.dispatch(item)

    def _step_ready(self) -> bool:
        c = self.clock
        if c is None or not self.participant.fresh(c.step):
            return False
        state = self.platform.state
        if state is not None and (c.mode != ClockMode.LOCKSTEP or state.step >= c.step):
            return True
        # Lockstep: this step's state is normally in already; never stall the world on a lost one.
        if time.monotonic() - self._clock_wall > _STATE_WAIT_S:
            if state is None:
                self._step_done(c)
                return False
            return True
        return False

    def step(self) -> None:
        """One clock step: tick the tree once, answer the rest, command, report."""
        c, f, s = self.clock, self.facts, self.skills
        f.now, f.dt, f.lockstep = c.t, c.dt, c.mode == ClockMode.LOCKSTEP
        if f.lockstep and not c.running:
            self._step_done(c)  # the world's roll call: nothing moves until every participant is there
            return
        f.tick_no += 1
        f.alive_robots.update(self.roster.joined(f.lockstep))
        self.steering.cmd, f.why = (0.0, 0.0), None
        self.checks.watch_motion(self.cmd_last)
        self.checks.track_speed()
        self.publisher.write_blackboard(s.help.reason)
        self.tree.tick()
        transferring, calling = s.transfer.round is not None, s.help.reason
        self.commitment.watch_queue(calling.value if calling is not None else None, transferring)
        self.commitment.apply(s.bidder.flush(self.commitment.busy_reason(), helping=calling is not None,
                                             queue_open=self.commitment.queue_open(transferring)))  # fmt: skip
        if s.recharger.active and s.recharger.last_tick != f.tick_no:
            s.recharger.cancel()
        s.executor.timers()
        self._step_aside()
        self.cmd_last = self._clamped(self.steering.cmd)
        self.platform.send_velocity(*self.cmd_last)
        queued = s.recharger.phase == "queued" or self.aside.active
        rank = WAITING_PRIORITY if queued else self._priority()
        self.intent.send(f.now, self.platform.pose(), *self.cmd_last, self.driver.waypoints, rank,
                         queued or self.driver.giving_way)  # fmt: skip
        self.publisher.info()
        self.publisher.plan()
        self.publisher.blackboard_changes(self.tree)
        f.transferred = False
        if f.tick_no % 100 == 0 or s.bidder.bids_sent != self._bids_trimmed:
            self._bids_trimmed = s.bidder.bids_sent
            memory.trim()  # planning and bidding leave freed arrays in the heap
        self._step_done(c)

    def _step_aside(self) -> None:
        """A robot standing in a neighbour's announced way steps aside (``yielding``): standing means the tree
        commands nothing this step, drives nowhere, and the robot is neither docked nor calling for help."""
        f, d = self.facts, self.driver
        st = f.body.state
        if st is None:
            return
        standing = (self.steering.cmd == (0.0, 0.0) and not (d.stepped_at == f.now and d.underway)
                    and not f.body.docked() and self.skills.help.reason is None)  # fmt: skip
        near, busy = self._crowd(st.pose, f.now), self._priority() >= 0
        cmd = self.aside.step(f.now, st.pose, (st.velocity.v, st.velocity.w), st.scan, near, standing=standing,
                              busy=busy, keep_out=approaches(f.map_stations))  # fmt: skip
        if cmd is not None:
            self.steering.cmd = cmd

    def _priority(self) -> int:
        """Right of way (``neighbours``): the task's priority, or below every task without one."""
        a = self.facts.assignment
        return a.task.header.priority if a is not None and a.task is not None else IDLE_PRIORITY

    def _crowd(self, pose, t: float) -> list[tuple[Neighbour, bool]]:
        """The neighbours near ``pose``, each with whether it has the right of way over this robot."""
        me, mine = self.id, self._priority()
        return [(n, n.outranks(me, mine)) for n in self.neighbours.near(pose.x, pose.y, t)]

    def _step_done(self, c: Clock) -> None:
        self.participant.done(c.step, lockstep=c.mode == ClockMode.LOCKSTEP)

    def _clamped(self, cmd: tuple[float, float]) -> tuple[float, float]:
        v = max(-self.cfg.max_v, min(self.cfg.max_v, cmd[0]))
        w = max(-self.cfg.max_w, min(self.cfg.max_w, cmd[1]))
        return v, w

    # The agent's own inputs ----------------------------------------------------------------------------
    def _on_clock(self, msg: Clock) -> None:
        self.roster.clock(msg)
        if msg.epoch > max(self.platform.epoch, self._new_epoch or 0) and self.platform.epoch:
            self._new_epoch = msg.epoch  # the world was restarted: register again before the next step
        elif self.clock is None or msg.step > self.clock.step:
            self.clock, self._clock_wall = msg, time.monotonic()

    def _register_again(self) -> None:
        """The world restarted (a higher ``Clock.epoch``): register with it again, where the body was, with
        its battery, odometer and collisions, and the last step seen, so the new world resumes after it."""
        st, c = self.platform.state, self.clock
        # Always a resume, even without a state yet: a registration from scratch would keep the new
        # world from taking over the fleet's time.
        resume = RobotResume(epoch=self.platform.epoch, step=max(c.step if c else 0, st.step if st else 0),
                             t=max(c.t if c else 0.0, st.stamp if st else 0.0))  # fmt: skip
        if st is not None:
            resume = msgspec.structs.replace(resume, pose=st.pose, battery_pct=st.battery_pct,
                                             odometer_m=st.odometer_m, collisions=st.collisions)  # fmt: skip
        old = self.platform.epoch
        try:
            spawn = self.platform.register_again(resume)
        except PlatformError as exc:  # tried again on the next loop: the world is there, it sends clocks
            log.warning("world restarted (epoch %d) but registering again failed: %s", self._new_epoch, exc)
            return
        self._new_epoch = None
        log.warning("world restarted (epoch %d -> %d): registered again at (%.2f, %.2f) after step %d", old,
                    self.platform.epoch, spawn.x, spawn.y, resume.step)  # fmt: skip

    def _serve_tree(self, env: Envelope) -> None:
        request: BtTreeRequest = env.msg
        self.node.reply(env, bt_tree_message(self.id, self.tree, self.tree_xml if request.with_xml else ""))

    @property
    def rejected(self) -> int:
        """Messages dropped: undecodable (the inbox) plus those a handler refused or failed on."""
        return self.publisher.rejected
