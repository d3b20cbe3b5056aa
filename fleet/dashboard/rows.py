"""The dashboard's table rows: one robot (``RobotRow``) and one task (``TaskRow``), each merged from
several messages and turned into JSON for the browser."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


def num(value: float | None, digits: int = 3) -> float | str | None:
    """A float rounded for the browser; infinities become the protocol's JSON names."""
    if value is None:
        return None
    if not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return round(value, digits)


@dataclass
class RobotRow:
    """One line of the robots table, merged from RobotState, RobotInfo, Bid, HelpCall and liveliness."""

    id: str
    alive: bool | None = None
    battery: float | None = None
    docked: bool = False
    dock_station: str | None = None
    immobile: bool = False
    distance: float = 0.0
    task: str | None = None
    task_state: str | None = None
    last_bid: float | str | None = None
    last_bid_task: str | None = None
    cid_rows: int | None = None
    cid_trained_at: float | None = None
    capabilities: list[str] = field(default_factory=list)
    help: str | None = None
    collisions: int = 0

    def state(self) -> str:
        """A one-word summary for the table and the robot's label on the map."""
        if self.alive is False:
            return "offline"
        if self.help:
            return "help"
        if self.immobile:
            return "immobile"
        if self.task:
            return self.task_state or "committed"
        if self.docked:
            return "charging"
        return "idle"

    def as_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "state": self.state(),
            "alive": self.alive,
            "battery": num(self.battery, 1),
            "docked": self.docked,
            "dock_station": self.dock_station,
            "distance": num(self.distance, 2),
            "task": self.task,
            "last_bid": self.last_bid,
            "last_bid_task": self.last_bid_task,
            "cid_rows": self.cid_rows,
            "cid_trained_at": num(self.cid_trained_at, 1),
            "capabilities": self.capabilities,
            "help": self.help,
            "collisions": self.collisions,
        }


@dataclass
class TaskRow:
    """One line of the tasks table: state from TaskStatus/TaskList, start and goal from announcements,
    predicted and actual dT/dB from the robot's TaskProgress."""

    id: str
    state: str = "queued"
    station: str | None = None
    robot: str | None = None
    start: tuple[float, float] | None = None
    goal: tuple[float, float] | None = None
    progress: float = 0.0
    dT_pred: float | None = None
    dB_pred: float | None = None
    dT_actual: float | None = None
    dB_actual: float | None = None
    round: int = 0
    t: float = 0.0
    reason: str = ""

    def as_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "state": self.state,
            "station": self.station,
            "robot": self.robot,
            "start": list(self.start) if self.start else None,
            "goal": list(self.goal) if self.goal else None,
            "progress": num(self.progress, 3),
            "dT_pred": num(self.dT_pred, 2),
            "dB_pred": num(self.dB_pred, 2),
            "dT_actual": num(self.dT_actual, 2),
            "dB_actual": num(self.dB_actual, 2),
            "round": self.round,
            "t": num(self.t, 2),
            "reason": self.reason,
        }


def base_task_id(auction_or_task: str) -> str:
    """``s1-0007/r2`` -> ``s1-0007``: a transfer round is the same task."""
    return auction_or_task.split("/r")[0]
