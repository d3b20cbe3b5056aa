"""What ``btfleet run`` hears of a fleet: an observer over Zenoh that turns messages into run events.

It subscribes to the coordination topics only (announcements, bids, awards, acknowledgements,
transfers, task status, progress, help calls, robot info, world events, the clock), never to the
per-step robot states, so it stays cheap at 50x real time. It decides nothing and sends nothing but
queries. Events carry the simulated time stamped in the message itself, and repeats (awards re-sent
until acknowledged, task status repeated while held, recurrent help calls) become one event, so the
events of a lockstep run do not depend on when messages happened to arrive.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass, field
from typing import Any

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.lockstep import stamp_of
from protocol.messages import (
    AuctionAnnouncement,
    Award,
    AwardAck,
    Bid,
    BidKind,
    Clock,
    HelpCall,
    RobotInfo,
    TaskProgress,
    TaskState,
    TaskStatus,
    TaskTransfer,
    TransferAck,
    WorldEvent,
    WorldEventKind,
    WorldMetrics,
)
from protocol.transport import Envelope, LivelinessChange, Node

FINAL = (TaskState.COMPLETED, TaskState.FAILED)
#: A help call from the same robot within this many simulated seconds continues the same episode.
HELP_EPISODE_GAP_S = 5.0
#: Topics counted as coordination traffic in ``summary.messages``.
COUNTED = (
    keys.ANNOUNCE, keys.BID, keys.AWARD, keys.AWARD_ACK, keys.TRANSFER, keys.TRANSFER_ACK, keys.TASK_STATUS,
    keys.PROGRESS, keys.HELP, keys.DOCK_REQUEST, keys.DOCK, keys.ROBOT_INFO, keys.STATION_INFO,
)  # fmt: skip


@dataclass
class TaskView:
    """What the observer knows of one task, from its owner station."""

    task_id: str
    station: str
    state: TaskState = TaskState.QUEUED
    robot: str | None = None
    round: int = 0
    t: float = 0.0
    robots: list[str] = field(default_factory=list)
    completed_t: float | None = None
    transfers: int = 0


class Observer:
    """Subscribes a client node to a fleet and keeps the run's events and live figures."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.events: list[dict[str, Any]] = []
        self.tasks: dict[str, TaskView] = {}
        self.clock: Clock | None = None
        self.messages: collections.Counter[str] = collections.Counter()
        self.message_stamps: dict[str, list[float]] = {}
        self.registered: set[str] = set()
        self.alive: dict[tuple[str, str], bool] = {}
        self.metrics: WorldMetrics | None = None
        self.collisions: collections.Counter[str] = collections.Counter()
        self.help_episodes = 0
        self.progress: dict[tuple[str, str], TaskProgress] = {}
        self.bids: dict[tuple[str, int, str], Bid] = {}
        self._awards: set[tuple[str, int, str]] = set()
        self._acks: set[tuple[str, int, str, bool]] = set()
        self._announces: set[tuple[str, int, str]] = set()
        self._transfers: set[tuple[str, int, str, str]] = set()
        self._transfer_acks: set[tuple[str, int, str]] = set()
        self._states: set[tuple[str, str, str | None, int]] = set()
        self._help_last: dict[str, tuple[float, str, str | None]] = {}
        self._trained: dict[str, float | None] = {}
        #: Set when the runner stops the fleet: processes leaving then are not news.
        self.stopping = False
        k = node.keys
        node.subscribe(
            [
                k.key(keys.CLOCK, WORLD_ID),
                k.key(keys.WORLD_EVENT, WORLD_ID),
                k.key(keys.WORLD_METRICS, WORLD_ID),
                *(k.any_speaker(t, role=r) for t in COUNTED for r in t.roles),
            ]
        )
        node.watch_liveliness()

    # Live figures -------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.clock.t if self.clock else 0.0

    def done(self) -> int:
        return sum(1 for v in self.tasks.values() if v.state == TaskState.COMPLETED)

    def failed(self) -> int:
        return sum(1 for v in self.tasks.values() if v.state == TaskState.FAILED)

    def finished(self, expected: int) -> bool:
        return len(self.tasks) >= expected and all(v.state in FINAL for v in self.tasks.values())

    def finished_by(self, expected: int, t: float) -> bool:
        """Every task final, by messages stamped at or before ``t`` (lockstep: a deterministic point)."""
        return self.finished(expected) and all(v.t <= t + 1e-9 for v in self.tasks.values())

    def message_count(self, until: float | None = None) -> dict[str, int]:
        """Coordination messages by topic, only those stamped at or before ``until`` when given."""
        return {
            topic: sum(1 for t in stamps if until is None or t <= until + 1e-9)
            for topic, stamps in sorted(self.message_stamps.items())
        }

    # Input --------------------------------------------------------------------------------------
    def pump(self, timeout: float = 0.0, limit: int | None = None) -> int:
        """Take what was received so far, at most ``limit`` items (waiting up to ``timeout`` s for the
        first); return how many."""
        if timeout > 0 and not len(self.node.inbox):
            self.node.inbox.wait(timeout)
        items = self.node.inbox.drain(limit)
        for item in items:
            if isinstance(item, LivelinessChange):
                self._liveliness(item)
            else:
                self._message(item)
        return len(items)

    def expect_task(self, task_id: str, station: str, fields: dict[str, Any]) -> None:
        """A task the runner submitted and its station accepted."""
        self.tasks.setdefault(task_id, TaskView(task_id, station))
        self.event(fields.pop("t", 0.0), "submitted", task_id=task_id, station=station, **fields)

    def event(self, t: float, kind: str, **fields: Any) -> None:
        self.events.append({"t": round(float(t), 6), "kind": kind, **fields})

    def _liveliness(self, item: LivelinessChange) -> None:
        before = self.alive.get((item.role, item.id))
        self.alive[(item.role, item.id)] = item.alive
        if before and not item.alive and item.role in ("robot", "station") and not self.stopping:
            self.event(self.t, f"{item.role}_vanished", id=item.id, wall=True)

    def _message(self, env: Envelope) -> None:
        topic, msg, speaker = env.parts.topic, env.msg, env.parts.speaker
        if topic in COUNTED:
            self.messages[f"{env.parts.role}.{topic.name}"] += 1
            self.message_stamps.setdefault(f"{env.parts.role}.{topic.name}", []).append(stamp_of(msg))
        handler = _HANDLERS.get(topic)
        if handler is not None:
            handler(self, msg, env.parts.role, speaker)

    # Handlers -----------------------------------------------------------------------------------
    def _clock(self, msg: Clock, role: str, speaker: str) -> None:
        if self.clock is None or msg.step >= self.clock.step:
            self.clock = msg

    def _world_event(self, msg: WorldEvent, role: str, speaker: str) -> None:
        if msg.kind == WorldEventKind.REGISTERED and msg.robot:
            self.registered.add(msg.robot)
        if msg.kind == WorldEventKind.COLLISION:
            other = msg.other
            kind = "wall" if other == "wall" else ("robot" if other in self.registered else "obstacle")
            self.collisions[kind] += 1
            if kind == "obstacle":
                self.collisions["obstacle_stopped" if "robot stopped" in msg.detail else "obstacle_moving"] += 1
        self.event(msg.t, f"world.{msg.kind.value}", robot=msg.robot, other=msg.other, detail=msg.detail)

    def _metrics(self, msg: WorldMetrics, role: str, speaker: str) -> None:
        self.metrics = msg

    def _announce(self, msg: AuctionAnnouncement, role: str, speaker: str) -> None:
        key = (msg.auction_id, msg.round, speaker)
        if key in self._announces:
            return
        self._announces.add(key)
        if role == "robot":  # a robot auctions what it cannot finish: a transfer begins
            self.event(msg.t, "transfer_auction", task_id=msg.task.id, round=msg.round, from_robot=speaker)

    def _bid(self, msg: Bid, role: str, speaker: str) -> None:
        self.bids[(msg.auction_id, msg.round, msg.robot)] = msg

    def _award(self, msg: Award, role: str, speaker: str) -> None:
        key = (msg.auction_id, msg.round, msg.robot)
        if key in self._awards:
            return
        self._awards.add(key)
        self.event(msg.t, "award", task_id=msg.task_id, auction_id=msg.auction_id, round=msg.round,
                   robot=msg.robot, auctioneer=msg.auctioneer, value=msg.value)  # fmt: skip

    def _ack(self, msg: AwardAck, role: str, speaker: str) -> None:
        key = (msg.auction_id, msg.round, msg.robot, msg.accept)
        if key in self._acks:
            return
        self._acks.add(key)
        self.event(msg.t, "award_ack", auction_id=msg.auction_id, round=msg.round, robot=msg.robot,
                   accept=msg.accept, reason=msg.reason)  # fmt: skip

    def _transfer(self, msg: TaskTransfer, role: str, speaker: str) -> None:
        key = (msg.auction_id, msg.round, msg.from_robot, msg.to_robot)
        if key in self._transfers:
            return
        self._transfers.add(key)
        task_id = msg.task.header.id
        view = self.tasks.get(task_id)
        if view is not None:
            view.transfers += 1
        done = sum(1 for s in msg.task.body if s.done)
        self.event(msg.t, "transfer", task_id=task_id, round=msg.round, from_robot=msg.from_robot,
                   to_robot=msg.to_robot, done_subtasks=done, handover=msg.handover_required)  # fmt: skip

    def _transfer_ack(self, msg: TransferAck, role: str, speaker: str) -> None:
        key = (msg.auction_id, msg.round, msg.robot)
        if key not in self._transfer_acks:
            self._transfer_acks.add(key)
            self.event(msg.t, "transfer_ack", auction_id=msg.auction_id, round=msg.round, robot=msg.robot, ok=msg.ok)

    def _status(self, msg: TaskStatus, role: str, speaker: str) -> None:
        if role != "station":  # the owner station is the one source of a task's state
            return
        key = (msg.task_id, msg.state.value, msg.robot, msg.round)
        if key in self._states:
            return
        self._states.add(key)
        view = self.tasks.setdefault(msg.task_id, TaskView(msg.task_id, msg.station))
        if view.state in FINAL and msg.state not in FINAL:
            return  # a late repeat of an older state
        if msg.state == TaskState.TRANSFERRING:
            view.transfers = max(view.transfers, 1)
        view.state, view.round, view.t = msg.state, msg.round, msg.t
        if msg.robot:
            view.robot = msg.robot
            if msg.robot not in view.robots:
                view.robots.append(msg.robot)
        kind = msg.state.value if msg.state in FINAL else "task_state"
        if msg.state == TaskState.COMPLETED:
            view.completed_t = msg.t
        self.event(msg.t, kind, task_id=msg.task_id, state=msg.state.value, station=msg.station, robot=msg.robot,
                   round=msg.round, progress=round(msg.progress, 6), reason=msg.reason)  # fmt: skip

    def _progress(self, msg: TaskProgress, role: str, speaker: str) -> None:
        key = (msg.task_id, msg.robot)
        old = self.progress.get(key)
        if old is None or msg.t >= old.t:
            self.progress[key] = msg

    def _help(self, msg: HelpCall, role: str, speaker: str) -> None:
        last = self._help_last.get(msg.robot)
        episode = (msg.reason.value, msg.task_id)
        self._help_last[msg.robot] = (msg.t, *episode)
        if last is not None and last[1:] == episode and msg.t - last[0] <= HELP_EPISODE_GAP_S:
            return
        self.help_episodes += 1
        self.event(msg.t, "help", robot=msg.robot, reason=msg.reason.value, text=msg.text, task_id=msg.task_id,
                   x=round(msg.pose.x, 3), y=round(msg.pose.y, 3), battery_pct=round(msg.battery_pct, 3))  # fmt: skip

    def _robot_info(self, msg: RobotInfo, role: str, speaker: str) -> None:
        before = self._trained.get(msg.robot)
        self._trained[msg.robot] = msg.cid_trained_at
        if msg.cid_trained_at is not None and msg.cid_trained_at != before:
            self.event(msg.cid_trained_at, "retrained", robot=msg.robot, cid_rows=msg.cid_rows)

    # Derived ------------------------------------------------------------------------------------
    def prediction(self, task_id: str, robot: str) -> dict[str, Any] | None:
        """Predicted against actual dT (min) and dB (%) of the robot that completed ``task_id``."""
        prog = self.progress.get((task_id, robot))
        if prog is None:
            return None
        dt_pred, db_pred = prog.dT_pred_min, prog.dB_pred_pct
        if dt_pred == 0 and db_pred == 0:  # fall back on the winning bid's task leg
            bids = [b for (a, _, r), b in self.bids.items() if r == robot and a.split("/")[0] == task_id]
            if bids and bids[-1].kind == BidKind.BID and len(bids[-1].evaluations) >= 2:
                legs = bids[-1].evaluations[:2]
                dt_pred, db_pred = sum(e.dT for e in legs), sum(e.dB for e in legs)
        return {
            "task_id": task_id,
            "robot": robot,
            "dT_pred_min": round(dt_pred, 6),
            "dT_actual_min": round(prog.dT_actual_min, 6),
            "dB_pred_pct": round(db_pred, 6),
            "dB_actual_pct": round(prog.dB_actual_pct, 6),
            "distance_m": round(prog.distance_m, 3),
        }


_HANDLERS = {
    keys.CLOCK: Observer._clock,
    keys.WORLD_EVENT: Observer._world_event,
    keys.WORLD_METRICS: Observer._metrics,
    keys.ANNOUNCE: Observer._announce,
    keys.BID: Observer._bid,
    keys.AWARD: Observer._award,
    keys.AWARD_ACK: Observer._ack,
    keys.TRANSFER: Observer._transfer,
    keys.TRANSFER_ACK: Observer._transfer_ack,
    keys.TASK_STATUS: Observer._status,
    keys.PROGRESS: Observer._progress,
    keys.HELP: Observer._help,
    keys.ROBOT_INFO: Observer._robot_info,
}
