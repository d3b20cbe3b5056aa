"""What the dashboard knows about a fleet: everything it heard, folded into JSON-ready sections.

``FleetState.apply(envelope)`` takes one decoded message (or a liveliness change) and updates the
sections it touches; every section has a version that rises when it changes, so the push loop sends a
browser only the sections that changed since its last frame. Nothing here talks to Zenoh or the browser:
the bridge feeds it, the web app reads it.

Sections: ``clock``, ``map`` (the occupancy grid, base64), ``world`` (robots, obstacles, stations now),
``robots`` (the robots table), ``tasks``, ``help`` (help calls and world alerts), ``bt`` (live node
statuses per robot), ``trees`` (which robots' trees are loaded), ``stations``, ``meta``, ``paths`` (each
robot's planned path) and ``blackboard`` (each robot's blackboard entries).
"""

from __future__ import annotations

import collections
import json
import math
from typing import Any

from fleet.dashboard import sections
from fleet.dashboard.rows import RobotRow, TaskRow, base_task_id, num
from protocol.codec import to_jsonable
from protocol.messages import (
    AuctionAnnouncement,
    Award,
    Bid,
    BtBlackboard,
    BtStatus,
    BtTree,
    Clock,
    HelpCall,
    HelpList,
    OccupancyGrid,
    PlannedPath,
    RobotInfo,
    RobotState,
    StationInfo,
    TaskList,
    TaskProgress,
    TaskStatus,
    TaskTransfer,
    WorldEvent,
    WorldSnapshot,
)
from protocol.transport import Envelope, LivelinessChange

SECTIONS = tuple(sections.BUILDERS)
#: World events that are alerts on the map and in the alerts table.
ALERT_EVENTS = ("collision", "battery_empty", "rejected")
MAX_ALERTS = 50
#: History for the time slider: one frame per ``HISTORY_PERIOD`` simulated seconds, at most ``HISTORY_FRAMES``.
HISTORY_PERIOD = 0.5
HISTORY_FRAMES = 7200


class FleetState:
    """Everything heard about one fleet, as versioned JSON sections."""

    def __init__(self, fleet: str) -> None:
        self.fleet = fleet
        self.versions: dict[str, int] = dict.fromkeys(SECTIONS, 0)
        self._cache: dict[str, tuple[int, str]] = {}
        self.clock: dict[str, Any] | None = None
        self.grid: OccupancyGrid | None = None
        self.poses: dict[str, dict[str, Any]] = {}
        self.obstacles: list[list[Any]] = []
        self.stations_static: list[dict[str, Any]] = []
        self.station_info: dict[str, dict[str, Any]] = {}
        self.station_alive: dict[str, bool] = {}
        self.robots: dict[str, RobotRow] = {}
        self.tasks: dict[str, TaskRow] = {}
        self.help: dict[tuple[str, str], dict[str, Any]] = {}
        self.alerts: collections.deque[dict[str, Any]] = collections.deque(maxlen=MAX_ALERTS)
        self.bt: dict[str, dict[str, Any]] = {}
        self.trees: dict[str, BtTree] = {}
        #: Per robot: the path it drives now (``points`` flat, as the robot sends them).
        self.paths: dict[str, dict[str, Any]] = {}
        #: Per robot: its blackboard entries, folded from BtBlackboard changes and keyframes.
        self.blackboards: dict[str, dict[str, Any]] = {}
        self.history: collections.deque[dict[str, Any]] = collections.deque(maxlen=HISTORY_FRAMES)
        self._next_frame_t = 0.0
        self.received = 0
        self.dropped: collections.Counter[str] = collections.Counter()
        self.errors: collections.Counter[str] = collections.Counter()
        #: Per robot, (t, dT error, dB error) of every finished task: the CID's prediction error history.
        self.prediction_errors: dict[str, list[list[float]]] = {}
        #: The latest real bid per (robot, task): the winner's evaluations are the task's prediction.
        self._bids: dict[tuple[str, str], Bid] = {}

    # ---- versions and JSON --------------------------------------------------------------------------
    def touch(self, *sections: str) -> None:
        for name in sections:
            self.versions[name] += 1

    def section_json(self, name: str) -> str:
        """The section as JSON text, built once per version however many browsers read it."""
        version = self.versions[name]
        cached = self._cache.get(name)
        if cached is None or cached[0] != version:
            cached = (version, json.dumps(sections.BUILDERS[name](self), separators=(",", ":")))
            self._cache[name] = cached
        return cached[1]

    def full(self) -> dict[str, Any]:
        """Every section as data (for ``/api/state``)."""
        return {name: json.loads(self.section_json(name)) for name in SECTIONS}

    # ---- ingest -------------------------------------------------------------------------------------
    def apply(self, item: Envelope | LivelinessChange) -> None:
        """Fold one message into the state; a message that does not fit is counted, never raised."""
        try:
            if isinstance(item, LivelinessChange):
                self._on_liveliness(item)
                return
            self.received += 1
            handler = self._HANDLERS.get(type(item.msg))
            if handler is None:
                self.dropped[type(item.msg).__name__] += 1
                self.touch("meta")
                return
            handler(self, item.msg, item)
        except (ValueError, TypeError, KeyError, AttributeError) as exc:  # never let one message stop the loop
            self.errors[f"{type(item).__name__}: {type(exc).__name__}"] += 1
            self.touch("meta")

    def robot(self, robot_id: str) -> RobotRow:
        row = self.robots.get(robot_id)
        if row is None:
            row = self.robots[robot_id] = RobotRow(robot_id)
        return row

    def task(self, task_id: str) -> TaskRow:
        task_id = base_task_id(task_id)
        row = self.tasks.get(task_id)
        if row is None:
            row = self.tasks[task_id] = TaskRow(task_id)
        return row

    def _on_liveliness(self, change: LivelinessChange) -> None:
        if change.role == "robot":
            self.robot(change.id).alive = change.alive
            self.touch("robots")
            if not change.alive and self.paths.pop(change.id, None) is not None:
                self.touch("paths")  # a robot gone drives nowhere
        elif change.role == "station":
            self.station_alive[change.id] = change.alive
            self.touch("stations")

    def _on_clock(self, msg: Clock, env: Envelope) -> None:
        self.clock = {
            "t": msg.t,
            "step": msg.step,
            "dt": msg.dt,
            "mode": str(msg.mode),
            "speed": msg.speed,
            "running": msg.running,
        }
        self.touch("clock")

    def _on_grid(self, msg: OccupancyGrid) -> None:
        """The MAP queryable's answer (the bridge asks for it; it is not a publication)."""
        self.grid = msg
        self.stations_static = [to_jsonable(s) for s in msg.stations]
        self.touch("map", "world")

    def _on_state(self, msg: RobotState, env: Envelope) -> None:
        self.poses[msg.robot] = {
            "x": round(msg.pose.x, 3),
            "y": round(msg.pose.y, 3),
            "theta": round(msg.pose.theta, 3),
            "battery": round(msg.battery_pct, 2),
            "docked": msg.docked,
            "v": round(msg.velocity.v, 3),
            "w": round(msg.velocity.w, 3),
            "immobile": msg.immobile,
            "t": msg.stamp,
        }
        row = self.robot(msg.robot)
        row.battery = msg.battery_pct
        row.docked, row.immobile, row.dock_station = msg.docked, msg.immobile, msg.dock_station
        row.distance = msg.odometer_m
        row.collisions = msg.collisions.wall + msg.collisions.robot + msg.collisions.obstacle
        # battery and distance change every step: the table follows at the push rate anyway
        self.touch("world", "robots")
        self._record(msg.stamp)

    def _on_snapshot(self, msg: WorldSnapshot, env: Envelope) -> None:
        for brief in msg.robots:
            pose = self.poses.get(brief.id)
            if pose is None or pose.get("t", -1) < msg.t:
                self.poses[brief.id] = {
                    **(pose or {}),
                    "x": round(brief.x, 3),
                    "y": round(brief.y, 3),
                    "theta": round(brief.theta, 3),
                    "battery": round(brief.battery_pct, 2),
                    "docked": brief.docked,
                    "t": msg.t,
                }
                row = self.robot(brief.id)
                row.battery, row.docked = brief.battery_pct, brief.docked
        self.obstacles = [[o.id, round(o.x, 3), round(o.y, 3), o.radius] for o in msg.obstacles]
        if msg.stations and not self.stations_static:
            self.stations_static = [to_jsonable(s) for s in msg.stations]
        self.touch("world", "robots")
        self._record(msg.t)

    def _record(self, t: float) -> None:
        """Keep one frame per HISTORY_PERIOD of simulated time for the time slider."""
        if t < self._next_frame_t:
            if t + 10 * HISTORY_PERIOD < self._next_frame_t:  # the world restarted
                self.history.clear()
                self._next_frame_t = t
            else:
                return
        self._next_frame_t = t + HISTORY_PERIOD
        self.history.append(
            {
                "t": round(t, 3),
                "robots": [[rid, p["x"], p["y"], p["theta"], p.get("battery")] for rid, p in self.poses.items()],
                "obstacles": list(self.obstacles),
            }
        )

    def _on_event(self, msg: WorldEvent, env: Envelope) -> None:
        if msg.kind not in ALERT_EVENTS:
            return
        pose = self.poses.get(msg.robot or "")
        self.alerts.appendleft(
            {
                "kind": str(msg.kind),
                "robot": msg.robot,
                "other": msg.other,
                "detail": msg.detail,
                "t": round(msg.t, 2),
                "x": pose["x"] if pose else None,
                "y": pose["y"] if pose else None,
            }
        )
        self.touch("help")

    def _on_help(self, msg: HelpCall, env: Envelope) -> None:
        key = (msg.robot, str(msg.reason))
        old = self.help.get(key)
        self.help[key] = {
            "robot": msg.robot,
            "reason": str(msg.reason),
            "text": msg.text,
            "x": round(msg.pose.x, 3),
            "y": round(msg.pose.y, 3),
            "task_id": msg.task_id,
            "battery": round(msg.battery_pct, 1),
            "seq": msg.seq,
            "t": round(msg.t, 2),
            "count": (old["count"] + 1) if old else 1,
            "resolved": False,
        }
        self.robot(msg.robot).help = str(msg.reason)
        self.touch("help", "robots")

    def _on_help_list(self, msg: HelpList) -> None:
        """A station's recorded help calls (HELP_LIST queryable): resolved ones clear the robot's flag."""
        for rec in msg.calls:
            key = (rec.robot, rec.reason)
            entry = self.help.get(key)
            if entry is None:
                entry = self.help[key] = {
                    "robot": rec.robot,
                    "reason": rec.reason,
                    "text": rec.text,
                    "x": rec.x,
                    "y": rec.y,
                    "task_id": rec.task_id,
                    "battery": None,
                    "seq": 0,
                    "t": rec.t,
                    "count": rec.count,
                    "resolved": rec.resolved,
                }
            entry["resolved"] = rec.resolved
            entry["station"] = msg.station
            if rec.resolved and self.robot(rec.robot).help == rec.reason:
                self.robot(rec.robot).help = None
        self.touch("help", "robots")

    def _on_info(self, msg: RobotInfo, env: Envelope) -> None:
        row = self.robot(msg.robot)
        row.capabilities = list(msg.capabilities)
        row.task = msg.committed_task
        row.cid_rows = msg.cid_rows
        row.cid_trained_at = msg.cid_trained_at
        self.touch("robots")

    def _on_station_info(self, msg: StationInfo, env: Envelope) -> None:
        self.station_info[msg.station] = {
            "id": msg.station,
            "x": msg.pose.x,
            "y": msg.pose.y,
            "docks_total": msg.docks_total,
            "docks_free": msg.docks_free,
            "queued": msg.queued_tasks,
            "t": msg.t,
        }
        self.touch("stations")

    def _on_announce(self, msg: AuctionAnnouncement, env: Envelope) -> None:
        header = msg.task
        row = self.task(header.id)
        row.start, row.goal = (header.start.x, header.start.y), (header.goal.x, header.goal.y)
        row.station = row.station or header.owner_station
        if row.state in ("queued",):
            row.state = "auctioning"
        self.touch("tasks")

    def _on_bid(self, msg: Bid, env: Envelope) -> None:
        row = self.robot(msg.robot)
        row.last_bid = "cannot" if str(msg.kind) == "cannot" else num(msg.value, 3)
        row.last_bid_task = base_task_id(msg.auction_id)
        if msg.evaluations and str(msg.kind) != "cannot":
            self._bids[(msg.robot, row.last_bid_task)] = msg
        self.touch("robots")

    def _on_award(self, msg: Award, env: Envelope) -> None:
        row = self.task(msg.task_id)
        row.robot = msg.robot
        if msg.task is not None:
            header = msg.task.header
            row.start, row.goal = (header.start.x, header.start.y), (header.goal.x, header.goal.y)
        bid = self._bids.get((msg.robot, row.id))
        if bid is not None and row.dT_pred is None:
            # the winning bid's task leg (the second evaluation) is the prediction for the task itself
            leg = bid.evaluations[1] if len(bid.evaluations) > 1 else bid.evaluations[0]
            row.dT_pred, row.dB_pred = leg.dT, leg.dB
        self.touch("tasks")

    def _on_task_status(self, msg: TaskStatus, env: Envelope) -> None:
        row = self.task(msg.task_id)
        if msg.t < row.t and env.parts.role == "robot":
            return  # the station owns the record; an older robot report does not overwrite it
        row.state = str(msg.state)
        row.station = msg.station
        row.robot = msg.robot or row.robot
        row.progress = msg.progress
        row.round = msg.round
        row.t = msg.t
        row.reason = msg.reason
        if msg.robot:
            robot = self.robot(msg.robot)
            if row.state in ("completed", "failed"):
                if robot.task == row.id:
                    robot.task = None
            else:
                robot.task = row.id
            robot.task_state = row.state if robot.task == row.id else robot.task_state
        self.touch("tasks", "robots")

    def _on_task_list(self, msg: TaskList) -> None:
        """A station's TASKS answer: the authoritative record of every task it owns."""
        for rec in msg.tasks:
            header = rec.task.header
            row = self.task(header.id)
            row.start, row.goal = (header.start.x, header.start.y), (header.goal.x, header.goal.y)
            if rec.updated >= row.t:
                row.state, row.robot, row.round = str(rec.state), rec.robot, rec.round
                row.progress, row.t, row.reason = rec.progress, rec.updated, rec.reason
            row.station = msg.station
        self.touch("tasks")

    def _on_progress(self, msg: TaskProgress, env: Envelope) -> None:
        row = self.task(msg.task_id)
        row.robot = msg.robot
        if msg.dT_pred_min or msg.dB_pred_pct:
            row.dT_pred, row.dB_pred = msg.dT_pred_min, msg.dB_pred_pct
        row.dT_actual, row.dB_actual = msg.dT_actual_min, msg.dB_actual_pct
        if str(msg.state) == "completed" and row.dT_pred is not None:
            errors = self.prediction_errors.setdefault(msg.robot, [])
            point = [
                round(msg.t, 2),
                round(msg.dT_actual_min - row.dT_pred, 3),
                round(msg.dB_actual_pct - row.dB_pred, 3),
            ]
            if not errors or errors[-1][0] != point[0]:
                errors.append(point)
                self.touch("meta")
        self.touch("tasks", "robots")

    def _on_transfer(self, msg: TaskTransfer, env: Envelope) -> None:
        row = self.task(msg.task.header.id)
        row.state = "transferring"
        row.robot = msg.to_robot
        self.touch("tasks")

    def _on_bt_status(self, msg: BtStatus, env: Envelope) -> None:
        """Apply a tick's changes. A robot sends a tick only when something changed, so gaps in ticks are
        normal; what came before the first message heard is not known until a keyframe (``full``, or
        tick 1, whose changes are the whole tree), so until then the statuses are marked partial."""
        entry = self.bt.setdefault(msg.robot, {"tick": 0, "t": 0.0, "root": 0, "statuses": {}, "partial": True})
        if msg.full or msg.tick <= 1 or msg.tick < entry["tick"]:
            entry["statuses"] = {}  # a keyframe, or the robot restarted: earlier statuses mean nothing now
            entry["partial"] = not (msg.full or msg.tick <= 1)
        statuses = entry["statuses"]
        for node_id, status in msg.changes:
            if status == 0:
                statuses.pop(str(node_id), None)
            else:
                statuses[str(node_id)] = int(status)
        entry.update(tick=msg.tick, t=msg.t, root=int(msg.root))
        self.touch("bt")

    def _on_path(self, msg: PlannedPath, env: Envelope) -> None:
        """A robot's new plan (or the same one again for late listeners); no points: it drives nowhere."""
        old = self.paths.get(msg.robot)
        if old is not None and msg.t < old["t"] and msg.seq <= old["seq"]:
            return  # an older message overtaken by a newer one
        if old is not None and old["seq"] == msg.seq and old["t"] <= msg.t and len(old["points"]) == len(msg.points):
            old["t"] = msg.t  # the periodic repeat of the plan already shown: no redraw
            return
        self.paths[msg.robot] = {
            "seq": msg.seq,
            "t": round(msg.t, 3),
            "goal": [round(msg.goal.x, 3), round(msg.goal.y, 3)] if msg.goal else None,
            "points": [round(c, 3) for c in msg.points[: 2 * (len(msg.points) // 2)]],
        }
        self.touch("paths")

    def _on_blackboard(self, msg: BtBlackboard, env: Envelope) -> None:
        """Fold changes into the robot's entries; until a keyframe (``full``) they are marked partial."""
        entry = self.blackboards.get(msg.robot)
        if entry is None or msg.full or msg.tick < entry["tick"]:
            # a keyframe, the first message heard, or a restarted robot: earlier entries mean nothing now
            entry = self.blackboards[msg.robot] = {"tick": 0, "t": 0.0, "entries": {}, "partial": not msg.full}
        entries = entry["entries"]
        for key in msg.removed:
            entries.pop(key, None)
        entries.update(msg.entries)
        entry.update(tick=msg.tick, t=round(msg.t, 3), truncated=msg.truncated)
        self.touch("blackboard")

    def set_tree(self, tree: BtTree) -> None:
        """A robot's BT_TREE answer."""
        self.trees[tree.robot] = tree
        self.touch("trees")

    _HANDLERS = {
        Clock: _on_clock,
        RobotState: _on_state,
        WorldSnapshot: _on_snapshot,
        WorldEvent: _on_event,
        HelpCall: _on_help,
        RobotInfo: _on_info,
        StationInfo: _on_station_info,
        AuctionAnnouncement: _on_announce,
        Bid: _on_bid,
        Award: _on_award,
        TaskStatus: _on_task_status,
        TaskProgress: _on_progress,
        TaskTransfer: _on_transfer,
        BtStatus: _on_bt_status,
        PlannedPath: _on_path,
        BtBlackboard: _on_blackboard,
    }

    def apply_reply(self, msg: Any) -> None:
        """Fold a queryable's answer (map, task list, help list, tree) into the state."""
        if isinstance(msg, OccupancyGrid):
            self._on_grid(msg)
        elif isinstance(msg, TaskList):
            self._on_task_list(msg)
        elif isinstance(msg, HelpList):
            self._on_help_list(msg)
        elif isinstance(msg, BtTree):
            self.set_tree(msg)

    def history_since(self, t0: float = 0.0, t1: float = math.inf) -> list[dict[str, Any]]:
        return [f for f in self.history if t0 <= f["t"] <= t1]
