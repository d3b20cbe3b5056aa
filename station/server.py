"""The station process: one main loop over one inbox, driving the auctioneer, docks and help desk.

Zenoh callbacks only enqueue. The loop drains the inbox in arrival order,
feeds each item to the part that owns it, commits what changed to SQLite and
only then publishes (TaskStatus, announcements, awards, dock answers). Time is
the world's ``Clock`` (``btfleet/<fleet>/world/main/clock``); the wall clock
only bounds how long the loop sleeps. Without a world, any process may publish
``Clock`` on that key (tests use a client node with role ``world`` and id
``main``): the station cannot tell the difference, and it decides nothing
before the first tick.

In lockstep (``Clock.mode == lockstep``) the station publishes ``StepDone``
for each step after that step's outputs.
"""

from __future__ import annotations

import collections
import logging
import signal
import threading
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from protocol import keys
from protocol.codec import ProtocolError, decode, encode
from protocol.keys import WORLD_ID
from protocol.lockstep import Participant, Roster, StepGate
from protocol.messages import (
    HISTORY_MAX,
    Clock,
    ClockMode,
    ErrorReply,
    HelpList,
    MapRequest,
    OccupancyGrid,
    Pose,
    StationInfo,
    SubmitReply,
    TaskEvent,
    TaskList,
    TaskQuery,
    TaskState,
    TaskSubmission,
    WorldEventKind,
)
from protocol.transport import Envelope, LivelinessChange, Node, TransportSettings

from .auctioneer import Auctioneer
from .deadlines import Deadlines
from .docks import Docks, ring
from .help import HelpDesk
from .identity import check_unique
from .intake import Area, Bounds, IntakeError, build_task, check
from .legs import LegPlanner
from .records import Event, TaskEntry
from .refusals import Refusals, sender_problem
from .rounds import Announce, AuctionConfig, Changed, Publish, SendAward
from .store import Store
from .waiting import waiting_spots

log = logging.getLogger("btfleet.station")


@dataclass
class StationConfig:
    fleet: str
    id: str
    pose: Pose
    docks: int = 2
    db: Path | str = "station.db"
    bounds: Bounds | None = None
    auction: AuctionConfig = field(default_factory=AuctionConfig)
    #: StationInfo is published on change and at least this often (simulated seconds).
    info_period_s: float = 1.0
    #: TaskStatus of held tasks is repeated this often, so other stations know who is busy.
    status_period_s: float = 2.0
    #: Re-ask the world's map queryable this often (wall seconds) until it answers.
    map_retry_s: float = 2.0
    sync: str = "FULL"


class StationServer:
    """One station: ``StationServer(config, settings).run(stop)``."""

    def __init__(self, config: StationConfig, settings: TransportSettings) -> None:
        self.cfg = config
        self.node = Node(settings, config.fleet, "station", config.id)  # first: no database without a router
        try:
            check_unique(self.node, config.id)  # nor while another live process is this station
            self.store = Store(config.db, config.id, config.sync)
        except Exception:
            self.node.close()
            raise
        self.auction = Auctioneer(config.id, config.auction, self.store.tasks())
        #: Tasks that end instead of waiting forever (stuck at one goal, requirements nobody meets).
        self.deadlines = Deadlines(self.auction)
        self.help = HelpDesk(self.store.help_calls())
        self.docks = Docks(config.id, ring(config.pose, config.docks), self.store.docks())
        self.docks.set_spots(waiting_spots(None, config.pose, self.docks.positions))  # the map's, once it answers
        self.area: Area | None = Area(config.bounds) if config.bounds else None
        self.clock: Clock | None = None
        #: Lockstep: this station's StepDone reports.
        self.steps = Participant(self.node, config.id, "station")
        #: Lockstep: inputs wait here until two steps after their stamp (protocol.lockstep).
        self.gate = StepGate()
        #: Robots joining, at steps that do not depend on timing in lockstep.
        self.roster = Roster()
        self._maps: collections.deque = collections.deque()
        self._pending: tuple[list[TaskSubmission], str] | None = None
        self._map_asked = -1e18
        self._last_info: tuple | None = None
        self._info_at = -1e18
        self._status_at = 0.0
        #: Inputs refused after decoding (impersonation, wrong station), by "<topic>: <reason>".
        self.refused = Refusals(log)
        self._declare()
        self._recover()

    # Set-up -------------------------------------------------------------------------------------------
    def _declare(self) -> None:
        n, k, sid = self.node, self.node.keys, self.cfg.id
        n.subscribe(
            [
                k.key(keys.CLOCK, WORLD_ID),
                k.any_speaker(keys.BID, subject=sid),
                k.any_speaker(keys.AWARD_ACK, subject=sid),
                k.any_speaker(keys.PROGRESS, subject=sid),
                k.any_speaker(keys.DOCK_REQUEST, subject=sid),
                k.any_speaker(keys.HELP),
                k.any_speaker(keys.ROBOT_INFO),
                k.any_speaker(keys.TASK_STATUS, role="station"),
                k.any_speaker(keys.TASK_STATUS, role="robot"),
                k.any_speaker(keys.ANNOUNCE, role="robot"),
                k.key(keys.WORLD_EVENT, WORLD_ID),
            ]
        )
        for topic in (keys.SUBMIT, keys.TASKS, keys.HELP_LIST):
            n.serve(topic)
        n.watch_liveliness("robot")
        n.declare_alive()

    def _recover(self) -> None:
        alive = set()
        for reply in self.node.session.liveliness().get(self.node.keys.alive_all("robot"), timeout=1.0):
            if reply.ok is not None:
                alive.add(str(reply.ok.key_expr).split("/")[3])
        self.auction.recover(alive)
        #: Dock users from before the restart, freed unless they show up alive within the grace period.
        self._dock_suspects = {r for r in [*self.docks.state.holders, *self.docks.state.queue] if r and r not in alive}
        self._dock_grace_until: float | None = None
        self._flush()
        held = sum(1 for e in self.auction.tasks.values() if e.held)
        log.info(
            "database %s: %d task(s), %d held, %d open; robots alive: %s",
            self.cfg.db,
            len(self.auction.tasks),
            held,
            self.auction.queued(),
            ", ".join(sorted(alive)) or "none",
        )

    # The loop -----------------------------------------------------------------------------------------
    def run(self, stop: threading.Event | None = None) -> None:
        """Serve until ``stop`` is set (or SIGINT/SIGTERM when run as the main thread)."""
        stop = stop or threading.Event()
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, lambda *_: stop.set())
        if self.area is None:
            log.info("no --bounds: asking the world's map queryable for the map")
        print(f"station {self.cfg.id} ready", flush=True)
        import time  # wall time only paces map requests, never a decision

        try:
            while not stop.is_set():
                self.node.inbox.wait(0.05)
                if self.area is None and time.monotonic() - self._map_asked > self.cfg.map_retry_s:
                    self._map_asked = time.monotonic()
                    self._ask_map()
                while self._maps:
                    self._take_map(self._maps.popleft())
                with self.auction.batch():  # rounds answered by this drain close together
                    for item in self.node.inbox.drain():
                        if self._gated(item):
                            self.gate.hold(item)
                        else:
                            self._safely(self._handle, item)
                # In lockstep StationInfo goes out with the step only: how queries (submissions) happen to
                # batch between steps must not change what is published.
                self._flush(info=self.clock is None or self.clock.mode != ClockMode.LOCKSTEP)
        finally:
            self.close()

    def _safely(self, handle, item) -> None:
        try:
            handle(item)
        except Exception:  # a bug must not take the station down with the fleet's tasks
            log.exception("failed to handle %s", getattr(item, "key", item))

    def _gated(self, item: Envelope | LivelinessChange) -> bool:
        """In lockstep, stamped inputs wait for their step (protocol.lockstep); queries and the clock do not."""
        if isinstance(item, LivelinessChange) or item.query is not None or item.parts.topic is keys.CLOCK:
            return False
        return self.clock is None or self.clock.mode == ClockMode.LOCKSTEP

    def close(self) -> None:
        try:
            self.node.close()
        finally:
            self.store.close()

    def _handle(self, item: Envelope | LivelinessChange) -> None:
        if isinstance(item, LivelinessChange):
            if item.role == "robot":
                self._liveliness(item.id, item.alive)
            return
        msg, parts = item.msg, item.parts
        topic = parts.topic
        a = self.auction
        problem = sender_problem(item, self.cfg.id)
        if problem:
            self.refused.add(topic.name, *problem)
            return
        if topic is keys.CLOCK:
            self.roster.clock(msg)
            self._tick(msg)
        elif topic is keys.SUBMIT:
            self._submit(item)
        elif topic is keys.TASKS:
            self.node.reply(item, self._tasks(msg))
        elif topic is keys.HELP_LIST:
            self.node.reply(item, HelpList(station=self.cfg.id, calls=self.help.query(msg)))
        elif topic is keys.BID:
            self.help.working_again(msg.robot)
            a.bid(msg)
        elif topic is keys.AWARD_ACK:
            a.ack(msg)
        elif topic is keys.PROGRESS:
            self.help.working_again(msg.robot)
            a.progress(msg)
        elif topic is keys.TASK_STATUS:
            a.status_seen(msg, parts.role, parts.speaker)
        elif topic is keys.ROBOT_INFO:
            self.deadlines.capabilities.heard(msg)
            a.robot_info(msg)
        elif topic is keys.ANNOUNCE:
            a.transfer_announced(msg, parts.speaker)
        elif topic is keys.HELP:
            if self.help.call(msg, a.t):
                log.warning("help call from %s (%s) at (%.2f, %.2f)", msg.robot, msg.reason, msg.pose.x, msg.pose.y)
                self.deadlines.help_call(msg)  # stuck at the same point too often: the task fails first
                a.robot_in_distress(msg.robot, msg.task_id, f"{msg.reason}: {msg.text}" if msg.text else msg.reason)
        elif topic is keys.DOCK_REQUEST:
            self._dock_answers(self.docks.request(msg, a.t))
        elif topic is keys.WORLD_EVENT and msg.kind == WorldEventKind.UNDOCKED:
            self._undocked(msg.robot)

    def rejected(self) -> dict[str, int]:
        """Every input refused so far, by "<topic>: <reason>": undecodable, impersonating, stale or unknown."""
        c = self.auction.counters
        out = {**self.node.inbox.rejected, **self.refused.counts}
        for name, count in (
            ("bid: late or unknown round", c.late_bids),
            ("ack: stale or unknown round", c.stale_acks),
            ("progress: stale report", c.stale_reports),
            ("progress: unknown task", c.unknown_reports),
        ):
            if count:
                out[name] = count
        return out

    def _undocked(self, robot: str | None) -> None:
        if robot and self.docks.dock_of(robot) is not None:
            self._dock_answers(self.docks.robot_gone(robot, self.auction.t))

    def _liveliness(self, robot: str, alive: bool) -> None:
        self.roster.liveliness(robot, alive)
        if alive:
            if self.clock is not None and self.clock.mode == ClockMode.FREE:
                self._joins(lockstep=False)
            return
        log.warning("robot %s vanished (liveliness)", robot)
        self.deadlines.capabilities.lost(robot)
        self.auction.robot_lost(robot)
        self._dock_answers(self.docks.robot_gone(robot, self.auction.t))

    def _joins(self, lockstep: bool) -> None:
        for robot in self.roster.joined(lockstep):
            self.auction.robot_alive(robot)

    def _tick(self, clock: Clock) -> None:
        lockstep = clock.mode == ClockMode.LOCKSTEP
        if lockstep and self.steps.lockstep and not self.steps.fresh(clock.step):
            # The world re-sends a step's clock while it waits for someone: step once, confirm again.
            self.steps.confirm(clock.step)
            return
        self.clock = clock
        # Inputs of this step are handled at this step's time, so what they cause is stamped with it.
        self.auction.lag = self.gate.lag(clock) if lockstep else 0.0
        self.auction.advance(clock.t)
        with self.auction.batch():  # the step's inputs first; rounds they complete close together
            self._joins(lockstep)
            for item in self.gate.release(clock) if lockstep else self.gate.release_all():
                self._safely(self._handle, item)
        self.auction.clock(clock.t)
        t = self.auction.t
        self.deadlines.tick(t)
        if self._dock_suspects:
            if self._dock_grace_until is None:
                self._dock_grace_until = t + self.cfg.auction.recover_grace_s
            elif t >= self._dock_grace_until:
                for robot in sorted(self._dock_suspects - self.auction.alive):
                    self._dock_answers(self.docks.robot_gone(robot, t))
                self._dock_suspects = set()
        self._dock_answers(self.docks.resend(t))  # reservations not acknowledged yet
        if t - self._status_at >= self.cfg.status_period_s:
            self._status_at = t
            for entry in self.auction.tasks.values():
                if entry.held:
                    self.node.publish(keys.TASK_STATUS, entry.status(self.cfg.id, t))
        if lockstep:
            self._flush()
        self.steps.done(clock.step, lockstep)

    # Intake and queries ------------------------------------------------------------------------------
    def _submit(self, item: Envelope) -> None:
        sub: TaskSubmission = item.msg
        try:
            if self.area is None:
                raise IntakeError(
                    "goal",
                    f"station {self.cfg.id} cannot check the task yet: the world's map has not answered "
                    "(start the world, or the station with --bounds)",
                )
            check(sub, self.area)
        except IntakeError as exc:
            log.info("refused a submission: %s", exc)
            self.node.reply(item, SubmitReply(ok=False, station=self.cfg.id, error=str(exc), field=exc.field))
            return
        entry, _ = self._accept(sub)  # committed before the reply
        warning = self.deadlines.warning(sub.requirements, self.cfg.id)
        self.node.reply(item, SubmitReply(ok=True, task_id=entry.id, station=self.cfg.id, warning=warning))

    def _accept(self, sub: TaskSubmission) -> tuple[TaskEntry, bool]:
        now = self.auction.t

        def build(task_id: str, seq: int) -> TaskEntry:
            task = build_task(sub, task_id, self.cfg.id, self.cfg.fleet, now)
            return TaskEntry(task=task, seq=seq, not_before=sub.release_time, created=now, updated=now)

        entry, new = self.store.add_task(build, sub.client_ref)
        if new:
            log.info("accepted %s: %s -> %s", entry.id, _xy(sub.start), _xy(sub.goal))
            self.auction.submitted(entry)
        return entry, new

    def preload(self, subs: list[TaskSubmission], source: str) -> None:
        """Accept tasks from a file at start; a task already accepted (same client_ref) is skipped.

        Without ``--bounds`` they wait for the world's map, and are checked against it then.
        """
        if self.area is None:
            self._pending = (subs, source)
            return
        for i, sub in enumerate(subs):
            try:
                check(sub, self.area)
            except IntakeError as exc:
                raise IntakeError(exc.field, f"{source} task {i}: {exc}") from None
        added = sum(self._accept(sub)[1] for sub in subs)
        self._flush()
        log.info("%s: %d task(s), %d new", source, len(subs), added)

    def _tasks(self, q: TaskQuery) -> TaskList:
        records = [
            msgspec.structs.replace(e.record(), answers=self.auction.answers.get(e.id, ""), history=self._history(q, e))
            for e in self.auction.tasks.values()
            if (q.task_id is None or e.id == q.task_id) and (not q.states or e.state in q.states)
        ]
        return TaskList(station=self.cfg.id, tasks=records)

    def _history(self, q: TaskQuery, entry: TaskEntry) -> list[TaskEvent]:
        """The task's audit trail (its newest ``HISTORY_MAX`` events) when the query asks for one task's."""
        if not (q.history and q.task_id):
            return []
        trail = self.store.events(entry.id)[-HISTORY_MAX:]
        return [
            TaskEvent(t=e.t, state=TaskState(e.state), robot=e.robot, round=e.round, reason=e.reason) for e in trail
        ]

    # The world's map -----------------------------------------------------------------------------------
    def _ask_map(self) -> None:
        key = self.node.keys.key(keys.MAP, WORLD_ID)
        try:
            self.node.session.get(key, self._on_map_reply, payload=encode(MapRequest()), timeout=2.0)
        except Exception as exc:  # a closed session at shutdown
            log.debug("map request failed: %s", exc)

    def _on_map_reply(self, reply) -> None:  # Zenoh thread: enqueue only
        if reply.ok is not None:
            self._maps.append((str(reply.ok.key_expr), reply.ok.payload.to_bytes()))
            self.node.inbox._wakeup.set()

    def _take_map(self, item: tuple[str, bytes]) -> None:
        key, data = item
        try:
            grid = decode(data, OccupancyGrid, key)
        except ProtocolError:
            log.warning("the world's map reply is not a map: %s", decode(data, ErrorReply, key).error)
            return
        seeds = [(self.cfg.pose.x, self.cfg.pose.y), *((d.x, d.y) for d in self.docks.positions)]
        self.area = Area.from_grid(grid, seeds)  # points a robot can stop at, reachable from the stations
        try:  # the task's own legs go with its announcements (station.legs); without them robots plan them
            self.auction.legs = LegPlanner(grid).legs
        except ValueError as exc:
            log.warning("map %s: no task legs in announcements (%s)", grid.info.name, exc)
        site = next((s for s in grid.stations if s.id == self.cfg.id), None)
        if site is not None and site.docks and len(site.docks) >= self.docks.total:
            self.docks.positions = list(site.docks[: self.docks.total])
        self.docks.set_spots(waiting_spots(grid, self.cfg.pose, self.docks.positions))
        log.info("map %s: tasks must lie in %s", grid.info.name, self.area.bounds)
        if self._pending:
            subs, source = self._pending
            self._pending = None
            try:
                self.preload(subs, source)
            except IntakeError as exc:
                log.error("%s (the other tasks of the file were not accepted either)", exc)

    # Output ---------------------------------------------------------------------------------------------
    def _dock_answers(self, answers) -> None:
        if self.docks.changed:
            with self.store.transaction():
                self.store.save_docks(self.docks.state)
            self.docks.changed = False
        for answer in answers:
            self.node.publish(keys.DOCK, answer, subject=answer.robot)

    def _flush(self, info: bool = True) -> None:
        """Commit everything that changed, then publish what depends on it, in order (and StationInfo
        when ``info``)."""
        effects = self.auction.take()
        helps = self.help.take_dirty()
        if effects or helps:
            with self.store.transaction():
                for fx in effects:
                    if isinstance(fx, Changed):
                        s = fx.status
                        self.store.save(fx.entry)
                        self.store.append(Event(s.task_id, s.t, s.state.value, s.robot, s.round, s.progress, fx.reason))
                for h in helps:
                    self.store.save_help(h)
        t = self.auction.t
        for fx in effects:
            if isinstance(fx, Changed):
                log.info("%s %s: %s", fx.status.task_id, fx.status.state.value, fx.reason)
                self.node.publish(keys.TASK_STATUS, fx.status)
            elif isinstance(fx, Announce):
                self.node.publish(keys.ANNOUNCE, fx.msg)
            elif isinstance(fx, SendAward):
                self.node.publish(keys.AWARD, fx.msg, subject=fx.msg.robot)
            elif isinstance(fx, Publish):
                self.node.publish(keys.TASK_STATUS, fx.msg)
        if info:
            self._publish_info(t)

    def _publish_info(self, t: float) -> None:
        # Refusal counts ride along but are no reason to publish: when a late input is counted depends
        # on delivery, and what is published must not (lockstep runs are compared message by message).
        info = (self.docks.free, self.auction.queued())
        if self.clock is None and self._last_info is not None:
            return
        if info == self._last_info and t - self._info_at < self.cfg.info_period_s:
            return
        self._last_info, self._info_at = info, t
        msg = StationInfo(
            station=self.cfg.id,
            pose=self.cfg.pose,
            docks_total=self.docks.total,
            docks_free=self.docks.free,
            queued_tasks=info[1],
            t=t,
            rejected=dict(sorted(self.rejected().items())[:256]),
        )
        self.node.publish(keys.STATION_INFO, msg)


def _xy(p) -> str:
    return f"({p.x:g}, {p.y:g})"
