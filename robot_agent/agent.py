"""The robot process: one main loop that drains the inbox, ticks the behavior tree once per clock step
and publishes.

Per world clock step: read this step's ``RobotState`` into the platform, tick the tree (its leaves
call the bidder, executor, transfer, recharger and help signal), answer what the tree did not
negotiate, send the velocity command, publish the tree's status changes (and, when they changed, the
planned path and the blackboard) and, in lockstep, ``StepDone`` after everything else of the step.
Zenoh callbacks only enqueue; every decision reads simulated time from the world's ``Clock``. Malformed
messages are logged, counted and dropped by the inbox; a message that breaks a handler is logged and
counted too, and the robot carries on.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import msgspec

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.lockstep import KEEPALIVE_S, Roster, StepGate
from protocol.messages import (
    PATH_MAX_POINTS,
    BtTreeRequest,
    ClockMode,
    HelpReason,
    PlannedPath,
    Point,
    RobotInfo,
    RobotRegistration,
    RobotResume,
    StepDone,
)
from protocol.transport import Envelope, LivelinessChange, Node, TransportSettings
from robot_agent.config import RobotConfig

from . import leaves, memory, trees
from .bidder import Bidder
from .bt.builder import load_tree
from .bt.observers import BlackboardMonitor, bt_status_message, bt_tree_message
from .driver import Driver, DriveStep
from .executor import Executor
from .help import HelpSignal
from .motion import MotionLimits
from .platforms import PlatformError
from .platforms.world import ZenohWorldPlatform
from .recharge import Recharger
from .robot_cid import RobotCID
from .transfer import Transfer

log = logging.getLogger("btfleet.robot")

#: Who claims to speak must be who the message says it is from.
#: Every this many ticks the BtStatus is a keyframe (``full``): all reached nodes, not only the changes.
BT_KEYFRAME_TICKS = 50
_SPEAKER_FIELD = {"bid": "robot", "ack": "robot", "transfer_ack": "robot", "announce": "auctioneer",
                  "award": "auctioneer", "transfer": "from_robot", "dock": "station", "info": "station"}  # fmt: skip


#: Wall seconds to wait for this step's state before stepping without it (a lost message, never a decision).
_STATE_WAIT_S = 10.0


@dataclass
class CruiseSpeed:
    """How fast the robot drives: the CID's V for CanContinue and CanReturn ("the current speed", seed 3.3.5).

    The raw reading dips whenever the robot accelerates, turns on the spot or gives way, and the CID,
    trained on 0.1-0.5 m/s, extrapolates wildly below that: a robot turning at 0.06 m/s "could not
    continue" a task it had just won. So the reading is smoothed over ``tau_s`` of driving (standing does
    not count), starting from the last task's average, and never taken below ``floor``.
    """

    tau_s: float = 10.0
    floor: float = 0.1
    moving: float = 0.05
    smoothed: float | None = None

    def update(self, v: float, dt: float, start: float) -> None:
        if v <= self.moving:
            return
        k = min(1.0, dt / self.tau_s)
        before = start if self.smoothed is None else self.smoothed
        self.smoothed = before + k * (v - before)

    def value(self, fallback: float) -> float:
        return max(self.smoothed if self.smoothed is not None else fallback, self.floor)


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
        )
        self.platform = ZenohWorldPlatform(self.node, registration, config.connect_timeout_s)
        self.limits = MotionLimits(max_v=config.max_v, max_w=config.max_w, max_acc=config.max_acc, radius=config.radius)
        # Simulated time and the step being worked on.
        self.now = 0.0
        self.dt = 0.05
        self.clock = None
        self.lockstep = False
        self.done_step = -1
        #: monotonic() of the last StepDone or Keep-alive sent.
        self._heard_at = 0.0
        self.tick_no = 0
        #: Lockstep: inputs wait here until two steps after their stamp (protocol.lockstep).
        self.gate = StepGate()
        #: How far decisions trail the clock (0 when free-running); auction deadlines wait this much longer.
        self.lag = 0.0
        # What the robot holds and knows.
        self.assignment = None
        #: The task won while committed, started after NotifyFinish (queue depth 1).
        self.queued = None
        self.queue_depth = min(max(config.queue_depth, 0), 1)
        self.carrying: str | None = None
        self.transferred = False
        self.why: tuple[HelpReason, str] | None = None
        self.continue_reason = ""
        self.stations: dict = {}
        self.map_stations: list = []
        self.alive_robots: set[str] = set()
        #: Robots joining, at steps that do not depend on timing in lockstep.
        self.roster = Roster()
        self.cmd = self.cmd_last = (0.0, 0.0)
        self.handler_errors: collections.Counter[str] = collections.Counter()
        self._checks: dict[str, tuple] = {}
        self._cannot_continue: str | None = None
        #: Tasks this robot could not continue, and when: it bids CANNOT for them until it has recharged
        #: (else a bid made at the last task's speed wins the task back, and CanContinue gives it up again).
        self.gave_up: dict[str, float] = {}
        self._stuck_ref: tuple[float, float, float] | None = None
        self._stuck_until = -math.inf
        self.cruise = CruiseSpeed()
        self._info_at = -math.inf
        self._info_last: tuple | None = None
        self._clock_wall = 0.0
        self._bids_trimmed = 0
        self._plan_sent: int | None = None
        self._plan_at = -math.inf
        self.bb_monitor = BlackboardMonitor(
            config.id, period_s=config.blackboard_period_s, keyframe_s=config.blackboard_keyframe_s
        )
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
        self.map_stations = list(grid.stations)
        self.planner = Planner.from_occupancy_grid(grid, robot_radius=cfg.radius, margin=self.limits.plan_margin,
                                                   field_dir=cfg.field_cache)  # fmt: skip
        self.planner.warm()
        memory.trim()
        log.debug("RSS %.1f MB (peak %.1f) with the planner", memory.rss_mb(), memory.peak_mb())
        self.cid = RobotCID(
            self.planner,
            db=cfg.cid_db,
            arch=cfg.cid_arch,
            capabilities=cfg.capabilities,
            default_speed=cfg.max_v,
            threshold=cfg.retrain_threshold,
            min_rows=cfg.retrain_min_rows,
            max_epochs=cfg.retrain_epochs,
            seed=cfg.seed,
        )
        self.driver = Driver(self.planner, self.limits)
        self.executor = Executor(self)
        self.bidder = Bidder(self)
        self.transfer = Transfer(self)
        self.recharger = Recharger(self)
        self.help = HelpSignal(self)
        tree_path = Path(cfg.tree) if cfg.tree else trees.path("robot")
        self.tree_xml = tree_path.read_text()
        self.tree = load_tree(tree_path, leaves.registry(self), clock=lambda: self.now)
        self.tree.add_observer(self._publish_status)
        log.debug("RSS %.1f MB (peak %.1f) with CID and tree", memory.rss_mb(), memory.peak_mb())
        self._subscribe()
        self.platform.connect()
        log.debug("RSS %.1f MB (peak %.1f) registered", memory.rss_mb(), memory.peak_mb())
        log.info("registered at (%.2f, %.2f); CID %s (%s, %d rows)", self.platform.spawn.x, self.platform.spawn.y,
                 cfg.cid_db, self.cid.slot.model.layout, self.cid.store.count())  # fmt: skip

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
            ]
        )
        n.serve(keys.BT_TREE)
        n.watch_liveliness("robot")
        n.declare_alive()

    def close(self) -> None:
        try:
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
                    self._dispatch(item)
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
            self.lag = self.gate.lag(c)
            ready = self.gate.release(c)
        else:
            self.lag, ready = 0.0, self.gate.release_all()
        for item in ready:
            self._dispatch(item)

    def _step_ready(self) -> bool:
        c = self.clock
        if c is None or c.step <= self.done_step:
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
        c = self.clock
        self.now, self.dt, self.lockstep = c.t, c.dt, c.mode == ClockMode.LOCKSTEP
        if self.lockstep and not c.running:
            self._step_done(c)  # the world's roll call: nothing moves until every participant is there
            return
        self.tick_no += 1
        self.alive_robots.update(self.roster.joined(self.lockstep))
        self.cmd, self.why = (0.0, 0.0), None
        self._watch_motion()
        self._track_speed()
        self._write_blackboard()
        self.tree.tick()
        self._watch_queue()
        self.bidder.flush(self._busy_reason(), helping=self.help.reason is not None)
        if self.recharger.active and self.recharger.last_tick != self.tick_no:
            self.recharger.cancel()
        self.executor.timers()
        self.cmd_last = self._clamped(self.cmd)
        self.platform.send_velocity(*self.cmd_last)
        self._publish_info()
        self._publish_plan()
        self._publish_blackboard()
        self.transferred = False
        if self.tick_no % 100 == 0 or self.bidder.bids_sent != self._bids_trimmed:
            self._bids_trimmed = self.bidder.bids_sent
            memory.trim()  # planning and bidding leave freed arrays in the heap
        self._step_done(c)

    def _step_done(self, c) -> None:
        if c.mode == ClockMode.LOCKSTEP:
            self.node.publish(keys.STEP_DONE, StepDone(participant=self.id, role="robot", step=c.step))
            self._heard_at = time.monotonic()
        self.done_step = c.step

    def keep_alive(self) -> None:
        """Keep-alive, called between the parts of a long step: in lockstep, at most every KEEPALIVE_S
        wall seconds, repeat the StepDone of the last finished step. The world only notes that it heard
        from the robot; no decision reads it, so runs stay reproducible."""
        if not self.lockstep or self.done_step < 0 or time.monotonic() - self._heard_at < KEEPALIVE_S:
            return
        self.node.publish(keys.STEP_DONE, StepDone(participant=self.id, role="robot", step=self.done_step))
        self._heard_at = time.monotonic()

    def _clamped(self, cmd: tuple[float, float]) -> tuple[float, float]:
        v = max(-self.cfg.max_v, min(self.cfg.max_v, cmd[0]))
        w = max(-self.cfg.max_w, min(self.cfg.max_w, cmd[1]))
        return v, w

    # Inbox -------------------------------------------------------------------------------------------
    def _dispatch(self, item: Envelope | LivelinessChange) -> None:
        try:
            if isinstance(item, LivelinessChange):
                if item.role == "robot":
                    self.roster.liveliness(item.id, item.alive)
                    if not item.alive:
                        self.alive_robots.discard(item.id)
                return
            self._handle(item)
        except Exception as exc:  # a message must never take the robot down
            where = getattr(item, "key", "?")
            self.handler_errors[f"{where.split('/')[4] if where.count('/') >= 4 else where}: {type(exc).__name__}"] += 1
            log.exception("dropped a message on %s: %s", where, exc)

    def _handle(self, env: Envelope) -> None:
        msg, parts = env.msg, env.parts
        topic = parts.topic
        field_name = _SPEAKER_FIELD.get(topic.name)
        if field_name and parts.role != "world" and getattr(msg, field_name, parts.speaker) != parts.speaker:
            self.handler_errors[f"{topic.name}: speaker mismatch"] += 1
            log.warning("dropped %s on %s: it claims to come from %s", type(msg).__name__, env.key,
                        getattr(msg, field_name))  # fmt: skip
            if env.query is not None:
                env.query.drop()
            return
        if topic is keys.CLOCK:
            self.roster.clock(msg)
            if msg.epoch > max(self.platform.epoch, self._new_epoch or 0) and self.platform.epoch:
                self._new_epoch = msg.epoch  # the world was restarted: register again before the next step
            elif self.clock is None or msg.step > self.clock.step:
                self.clock, self._clock_wall = msg, time.monotonic()
        elif topic is keys.ROBOT_STATE:
            if msg.robot == self.id:
                self.platform.on_state(msg)
        elif topic is keys.ANNOUNCE:
            self.bidder.on_announce(msg, parts.role)
        elif topic is keys.AWARD:
            self.bidder.on_award(msg)
        elif topic is keys.BID:
            self.transfer.on_bid(msg)
        elif topic is keys.AWARD_ACK:
            self.transfer.on_ack(msg)
        elif topic is keys.TRANSFER:
            self.executor.on_transfer(msg)
        elif topic is keys.TRANSFER_ACK:
            self.transfer.on_transfer_ack(msg)
        elif topic is keys.TASK_STATUS:
            self.executor.on_status(msg, parts.role, parts.speaker)
            self.transfer.on_status(msg, parts.role, parts.speaker)
        elif topic is keys.DOCK:
            self.recharger.on_reservation(msg)
        elif topic is keys.STATION_INFO:
            self._station_info(msg)
        elif topic is keys.BT_TREE:
            self._serve_tree(env)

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

    def _station_info(self, info) -> None:
        """A station's pose and free docks; a station the map does not show becomes a return target too."""
        self.stations[info.station] = info
        where = (info.pose.x, info.pose.y)
        known = self.planner.stations.get(info.station)
        if known is None or math.dist(known, where) > 0.05:
            self.planner.stations[info.station] = where
            self.planner._fields.pop(info.station, None)  # its distance field is recomputed on demand
            self._checks.pop("return", None)

    def _serve_tree(self, env: Envelope) -> None:
        request: BtTreeRequest = env.msg
        self.node.reply(env, bt_tree_message(self.id, self.tree, self.tree_xml if request.with_xml else ""))

    @property
    def rejected(self) -> int:
        """Messages dropped: undecodable (the inbox) plus those a handler refused or failed on."""
        return sum(self.node.inbox.rejected.values()) + sum(self.handler_errors.values())

    # What leaves read ---------------------------------------------------------------------------------
    def position(self) -> tuple[float, float]:
        p = self.platform.pose()
        return p.x, p.y

    def battery(self) -> float:
        return self.platform.battery_pct()

    def odometer(self) -> float:
        return self.platform.odometer_m()

    def speed(self) -> float:
        """The CID's V for CanContinue and CanReturn (``CruiseSpeed``)."""
        return self.cruise.value(self.cid.avg_speed)

    def _track_speed(self) -> None:
        st = self.platform.state
        if st is not None:
            self.cruise.update(abs(st.velocity.v), self.dt, self.cid.avg_speed)

    def drive(self) -> DriveStep:
        st = self.platform.state
        step = self.driver.step(st.pose, (st.velocity.v, st.velocity.w), st.scan, self.now, self.dt)
        self.cmd = (step.v, step.w)
        return step

    def perceive(self) -> int:
        """Perception: this tick's state must be there, fresh, and the robot able to move."""
        st = self.platform.state
        if st is None:
            self.why = (HelpReason.PERCEPTION, "no state from the platform")
        elif self.now - st.stamp > self.cfg.stale_s:
            self.why = (HelpReason.PERCEPTION, f"state is {self.now - st.stamp:.1f} s old")
        elif st.immobile and not st.docked:
            self.why = (HelpReason.IMMOBILE, f"cannot move: battery {st.battery_pct:.1f} %")
        elif self.now < self._stuck_until:
            self.why = (HelpReason.STUCK, f"could not move 0.5 m in {self.cfg.stuck_s:g} s")
        else:
            return 2
        return 3

    def _watch_motion(self) -> None:
        """A robot that keeps trying to drive but stays within 0.5 m for ``stuck_s`` cannot move.

        Trying means commanding motion or having a drive under way: a boxed-in robot mostly stands and
        replans, which must count too."""
        st = self.platform.state
        if st is None or self.now < self._stuck_until:
            return
        driving = self.driver.underway and self.driver.stepped_at >= self.now - 2 * self.dt
        wants = abs(self.cmd_last[0]) > 0.05 or driving
        here = (st.pose.x, st.pose.y)
        ref = self._stuck_ref
        if not wants or ref is None or math.dist(here, ref[:2]) > 0.5:
            self._stuck_ref = (*here, self.now) if wants else None
            return
        if self.now - ref[2] > self.cfg.stuck_s:
            log.warning("stuck at (%.2f, %.2f) for %g s", *here, self.cfg.stuck_s)
            self._stuck_until = self.now + self.cfg.stuck_s
            self._stuck_ref = None

    def _check(self, name: str, key: tuple, compute):
        """A CID check, recomputed when ``key`` changes or ``check_period_s`` passed."""
        cached = self._checks.get(name)
        if cached is None or cached[0] != key or self.now - cached[1] >= self.cfg.check_period_s:
            cached = (key, self.now, compute())
            self._checks[name] = cached
            fb = getattr(cached[2], "final_battery", None)
            if fb is not None:  # the CID's predicted final battery, for monitors (CanContinue.FB)
                self.tree.blackboard[f"Can{name.capitalize()}.FB"] = round(fb, 1)
        return cached[2]

    def remaining_route_leg(self):
        """The rest of the task's route from the pose, and the length of the path being followed on it."""
        route = self.executor.remaining_route()
        following = self.driver.remaining(self.platform.pose(), route[1]) if len(route) > 1 else None
        return route, following

    def _can_reach_goal(self):
        route, following = self.remaining_route_leg()
        return self.cid.can_reach(route, self.battery(), self.speed(), following)

    def can_continue(self) -> bool:
        """CanContinue: FB > 0 along the rest of the task; once false it stays false for this task."""
        a = self.assignment
        if a is None or a.task is None:
            return True
        if self._cannot_continue == a.auction_id:
            self.why = (HelpReason.BATTERY, self.continue_reason)
            return False
        done = sum(s.done for s in a.task.body)
        result = self._check("continue", (a.auction_id, done), self._can_reach_goal)
        if not result.ok:
            self._cannot_continue = a.auction_id
            self.gave_up[a.task_id] = self.now
            self.continue_reason = result.reason
            self.why = (HelpReason.BATTERY, result.reason)
            log.info("cannot continue %s: %s", a.task_id, result.reason)
        return result.ok

    def can_return(self) -> bool:
        """CanReturn: FB > 0 on the way to the nearest station (true while docked)."""
        if self.platform.docked():
            return True
        result = self._check("return", (), lambda: self.cid.can_return(self.position(), self.battery(), self.speed()))
        if not result.ok:
            self.why = (HelpReason.CANNOT_RETURN, result.reason)
        return result.ok

    def _busy_reason(self) -> str:
        if self.assignment is not None:
            return f"committed to {self.assignment.task_id}"
        if self.why is not None:
            return f"calling for help: {self.why[0].value}"
        return "not negotiating now"

    # Commitment --------------------------------------------------------------------------------------
    def commit(self, assignment) -> None:
        self.assignment = assignment
        self.executor.begin(assignment)
        self._checks.pop("continue", None)
        self._publish_info(force=True)

    def enqueue(self, assignment) -> None:
        """A task won while committed: it waits until the current one is finished."""
        self.queued = assignment
        self._publish_info(force=True)

    def release(self, why: str, keep_queue: bool = False) -> None:
        """Free of the current task; start the queued one if ``keep_queue`` (else it is given back)."""
        a = self.assignment
        self.assignment = None
        self.driver.stop()
        if a is not None:
            log.info("free again (%s): %s", a.task_id, why)
        if self.queued is not None and keep_queue:
            nxt, self.queued = self.queued, None
            log.info("starting the queued %s", nxt.task_id)
            self.commit(nxt)
            return
        if self.queued is not None:
            self.give_back_queued(f"the task before it ended: {why}")
        self._publish_info(force=True)

    def give_back_queued(self, why: str) -> None:
        """Hand the queued task back to its owner (reported failed: the owner auctions it again)."""
        q, self.queued = self.queued, None
        if q is not None:
            log.info("giving the queued %s back: %s", q.task_id, why)
            self.executor.give_back(q, why)
            self._publish_info(force=True)

    def _watch_queue(self) -> None:
        """A robot calling for help or unable to finish its task gives its queued task back at once."""
        if self.queued is None:
            return
        a = self.assignment
        if self.help.reason is not None:
            self.give_back_queued(f"calling for help: {self.help.reason.value}")
        elif a is not None and (self._cannot_continue == a.auction_id or self.transfer.round is not None):
            self.give_back_queued(f"cannot finish {a.task_id}")

    def drop_task(self, why: str) -> None:
        self.executor.abort(why)

    # Publishing --------------------------------------------------------------------------------------
    def _publish_status(self, tree, changes) -> None:
        # a keyframe now and then, so a monitor that joins mid-run (the dashboard) sees the whole tree
        full = tree.tick_count % BT_KEYFRAME_TICKS == 0
        if changes or full:
            self.node.publish(keys.BT_STATUS, bt_status_message(self.id, tree, changes, full=full))

    def _publish_info(self, force: bool = False) -> None:
        a, q = self.assignment, self.queued
        state = (a.task_id if a else None, self.cid.rows, self.cid.trained_at, self.rejected, q.task_id if q else None)
        if not force and state == self._info_last and self.now - self._info_at < self.cfg.info_period_s:
            return
        self._info_last, self._info_at = state, self.now
        refused = sorted({**self.node.inbox.rejected, **self.handler_errors}.items())[:256]
        info = RobotInfo(robot=self.id, capabilities=list(self.cfg.capabilities), max_v=self.cfg.max_v,
                         committed_task=state[0], cid_rows=state[1], cid_trained_at=state[2], t=self.now,
                         rejected=dict(refused), queued_task=state[4])  # fmt: skip
        self.node.publish(keys.ROBOT_INFO, info)

    def _write_blackboard(self) -> None:
        """What the leaves read this tick, on the root blackboard: monitors show it, ports may read it."""
        bb, st, a = self.tree.blackboard, self.platform.state, self.assignment
        if st is not None:
            bb["pose"] = [round(st.pose.x, 2), round(st.pose.y, 2), round(st.pose.theta, 2)]
            bb["battery"] = round(st.battery_pct, 1)
            bb["docked"] = st.docked
        bb["task"] = a.task_id if a else None
        body = a.task.body if a is not None and a.task is not None else []
        i = next((k for k, sub in enumerate(body) if not sub.done), None)
        bb["subtask"] = f"{i + 1}/{len(body)} {type(body[i]).__name__}" if i is not None else None
        bb["carrying"] = self.carrying
        goal = self.driver.goal
        bb["goal"] = [round(goal[0], 2), round(goal[1], 2)] if goal is not None else None
        bb["help"] = self.help.reason.value if self.help.reason is not None else None

    def _publish_blackboard(self) -> None:
        msg = self.bb_monitor.message(self.tree)
        if msg is not None:
            self.node.publish(keys.BT_BLACKBOARD, msg)

    def _publish_plan(self) -> None:
        """The path being driven: on every change of plan, and every ``plan_period_s`` for late monitors."""
        seq = self.driver.plan_seq
        if seq == self._plan_sent and self.now - self._plan_at < self.cfg.plan_period_s:
            return
        self._plan_sent, self._plan_at = seq, self.now
        path = self.driver.waypoints()
        if len(path) > PATH_MAX_POINTS:  # the planner smooths to a few points; never send more than fits
            path = path[: PATH_MAX_POINTS - 1] + path[-1:]
        goal = self.driver.goal
        msg = PlannedPath(robot=self.id, seq=seq, t=self.now, goal=Point(x=goal[0], y=goal[1]) if goal else None,
                          points=[round(float(c), 2) for p in path for c in p])  # fmt: skip
        self.node.publish(keys.PATH, msg)
