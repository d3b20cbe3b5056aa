"""Task intake: check a TaskSubmission against the map and turn it into a Task with the station's header.

A refused submission raises ``IntakeError`` naming the field and what is wrong; nothing is written. The area
comes from the world's map (bounds, free cells, and where a robot can stop and be reached: ``station.reach``)
or from explicit ``--bounds``; without either, points are not checked and the station says so at start.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import msgspec

from protocol import keys
from protocol.keys import Keys
from protocol.messages import (
    Drop,
    GoTo,
    Handover,
    OccupancyGrid,
    Pick,
    Point,
    SubTask,
    Task,
    TaskHeader,
    TaskSubmission,
    Wait,
)

from .reach import Reach

CAPABILITY = re.compile(r"^[a-z][a-z0-9_]{0,31}$")


class IntakeError(ValueError):
    """A submission the station refuses: ``field`` names the part that is wrong."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(message)


@dataclass(frozen=True)
class Bounds:
    """An axis-aligned rectangle of the map, in metres."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def contains(self, p: Point) -> bool:
        return self.xmin <= p.x <= self.xmax and self.ymin <= p.y <= self.ymax

    def __str__(self) -> str:
        return f"x {self.xmin:g}..{self.xmax:g}, y {self.ymin:g}..{self.ymax:g}"


@dataclass(frozen=True)
class Area:
    """Where tasks may go: a rectangle and, when the world's map is known, its free cells."""

    bounds: Bounds
    grid: OccupancyGrid | None = None
    #: Where a robot can stop and be reached (``station.reach``), with the grid.
    reach: Reach | None = None

    @classmethod
    def from_grid(cls, grid: OccupancyGrid, seeds: list[tuple[float, float]] = ()) -> Area:
        """The map's area; a point must also be reachable from ``seeds`` (stations and docks) on it."""
        info = grid.info
        x0, y0 = info.origin.x, info.origin.y
        seeds = [
            *seeds,
            *((s.pose.x, s.pose.y) for s in grid.stations),
            *((d.x, d.y) for s in grid.stations for d in s.docks),
        ]
        bounds = Bounds(x0, y0, x0 + info.width * info.resolution, y0 + info.height * info.resolution)
        return cls(bounds, grid, Reach(grid, seeds))

    def problem(self, p: Point) -> str | None:
        """Why ``p`` is not a place a robot can go, or None."""
        if not self.bounds.contains(p):
            return f"({p.x:g}, {p.y:g}) is outside the map ({self.bounds})"
        if self.grid is None:
            return None
        info = self.grid.info
        col = min(int((p.x - info.origin.x) / info.resolution), info.width - 1)
        row = min(int((p.y - info.origin.y) / info.resolution), info.height - 1)
        index = row * info.width + col
        if index >= len(self.grid.data):
            return None
        cell = int.from_bytes(self.grid.data[index : index + 1], "little", signed=True)
        if cell < 0:
            return f"({p.x:g}, {p.y:g}) lies in an unknown cell of map {info.name!r}"
        if cell >= 50:
            return f"({p.x:g}, {p.y:g}) lies in an occupied cell of map {info.name!r}"
        return self.reach.problem(p.x, p.y) if self.reach is not None else None


def parse_point(text: str, what: str = "point") -> Point:
    """``"3.5,-2"`` -> Point; a clear error otherwise."""
    parts = [p.strip() for p in text.split(",")]
    try:
        if len(parts) != 2:
            raise ValueError
        return Point(x=float(parts[0]), y=float(parts[1]))
    except (ValueError, msgspec.ValidationError):
        raise IntakeError(what, f"{what} {text!r} is not X,Y in metres (e.g. 3.5,-2)") from None


def parse_bounds(text: str) -> Bounds:
    """``"xmin,ymin,xmax,ymax"`` -> Bounds."""
    try:
        xmin, ymin, xmax, ymax = (float(v) for v in text.split(","))
    except ValueError:
        raise IntakeError("bounds", f"bounds {text!r} are not XMIN,YMIN,XMAX,YMAX in metres") from None
    if not (xmin < xmax and ymin < ymax):
        raise IntakeError("bounds", f"bounds {text!r} are empty: need XMIN < XMAX and YMIN < YMAX")
    return Bounds(xmin, ymin, xmax, ymax)


def parse_subtasks(text: str) -> list[SubTask]:
    """``"goto:1,2;pick;goto:5,5;drop;wait:10"`` -> sub-tasks, in order."""
    out: list[SubTask] = []
    for i, item in enumerate(s.strip() for s in text.split(";")):
        if not item:
            continue
        kind, _, arg = item.partition(":")
        kind = kind.strip().lower().replace("-", "_")
        try:
            if kind in ("goto", "go_to"):
                p = parse_point(arg, f"sub-task {i} (goto)")
                out.append(GoTo(x=p.x, y=p.y))
            elif kind == "pick":
                out.append(Pick(item=arg or "payload"))
            elif kind == "drop":
                out.append(Drop(item=arg or "payload"))
            elif kind == "wait":
                out.append(Wait(duration_s=float(arg)))
            else:
                raise IntakeError("subtasks", f"sub-task {i} {item!r}: unknown kind {kind!r} (goto, pick, drop, wait)")
        except (ValueError, msgspec.ValidationError) as exc:
            if isinstance(exc, IntakeError):
                raise
            raise IntakeError("subtasks", f"sub-task {i} {item!r}: {exc}") from None
    return out


def parse_capabilities(values: list[str]) -> list[str]:
    """Comma-separated or repeated ``--requires`` values -> capability names, checked."""
    caps = [c.strip() for v in values for c in v.split(",") if c.strip()]
    for c in caps:
        if not CAPABILITY.match(c):
            raise IntakeError(
                "requirements",
                f"capability {c!r} is not valid: use lower-case letters, digits and '_', starting with a letter",
            )
    return caps


def check(sub: TaskSubmission, area: Area | None) -> None:
    """Raise ``IntakeError`` for the first thing wrong with ``sub``."""
    parse_capabilities(sub.requirements)
    if len(set(sub.requirements)) != len(sub.requirements):
        raise IntakeError("requirements", f"requirements {sub.requirements} name a capability twice")
    for i, s in enumerate(sub.body):
        if isinstance(s, Handover):
            raise IntakeError(f"body[{i}]", "handover sub-tasks are added by transfers, not submitted")
        if s.done:
            raise IntakeError(f"body[{i}]", "a submitted sub-task cannot already be done")
    if area is None:
        return
    for name, point in (("start", sub.start), ("goal", sub.goal)):
        problem = area.problem(point)
        if problem:
            raise IntakeError(name, f"{name} {problem}")
    for i, s in enumerate(sub.body):
        if isinstance(s, GoTo):
            problem = area.problem(Point(x=s.x, y=s.y))
            if problem:
                raise IntakeError(f"body[{i}]", f"sub-task {i} goes to {problem}")


def build_task(sub: TaskSubmission, task_id: str, station: str, fleet: str, now: float) -> Task:
    """The Task a checked submission becomes: the station is auctioneer and owner."""
    header = TaskHeader(
        id=task_id,
        auctioneer=station,
        auctioneer_role="station",
        reply_key=Keys(fleet).any_speaker(keys.BID, subject=station),
        owner_station=station,
        start=sub.start,
        goal=sub.goal,
        requirements=list(sub.requirements),
        priority=sub.priority,
        created=now,
        estimated_length_m=((sub.goal.x - sub.start.x) ** 2 + (sub.goal.y - sub.start.y) ** 2) ** 0.5,
    )
    body = list(sub.body) or [GoTo(x=sub.start.x, y=sub.start.y), GoTo(x=sub.goal.x, y=sub.goal.y)]
    return Task(header=header, body=body)
