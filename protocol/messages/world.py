"""The world's clock, lockstep handshake, static map and monitor snapshots.

Simulated time is the only time: every other process reads it from ``Clock``.
In lockstep the world advances a step only after every participant has sent
``StepDone`` for the previous one.
"""

from __future__ import annotations

import enum
from typing import Annotated

import msgspec

from .common import Count, Id, Message, Metres, Percent, Point, Pose, SimTime


class ClockMode(enum.StrEnum):
    FREE = "free"
    LOCKSTEP = "lockstep"


class Clock(Message, kw_only=True):
    """The current simulated time; published once per world step."""

    t: SimTime
    step: Count
    dt: Annotated[float, msgspec.Meta(gt=0, le=10)]
    mode: ClockMode = ClockMode.FREE
    #: Simulated seconds per wall second requested (free mode).
    speed: Annotated[float, msgspec.Meta(gt=0, le=1e6)] = 1.0
    #: False during a lockstep roll call: the world waits for its expected participants, who answer
    #: ``StepDone`` without acting, so that the first step acted on sees the whole fleet.
    running: bool = True
    #: The world process's incarnation: it rises when the world is restarted (0: a world that does not say).
    #: Robots that see a higher one register again (``RobotRegistration.resume``).
    epoch: Count = 0
    #: Lockstep: the robots the world waits for at this step, in id order (empty when free-running).
    #: Participants learn of a robot from the last clock of the step before (``protocol.lockstep.Roster``),
    #: so every run learns of it at the same step; liveliness arrives whenever the network brings it.
    robots: Annotated[list[Id], msgspec.Meta(max_length=10_000)] = []


class StepDone(Message, kw_only=True):
    """A participant has published everything for ``step`` (lockstep)."""

    participant: Id
    role: str = "robot"
    step: Count


class StationSite(msgspec.Struct, kw_only=True):
    """A station as the map defines it: pose and dock positions."""

    id: Id
    pose: Pose
    docks: list[Point] = []


class MapInfo(msgspec.Struct, kw_only=True):
    """Occupancy-grid geometry: cell (0, 0) is the lower-left cell, at ``origin``."""

    name: str
    resolution: Annotated[float, msgspec.Meta(gt=0, le=100)]
    width: Annotated[int, msgspec.Meta(ge=1, le=20000)]
    height: Annotated[int, msgspec.Meta(ge=1, le=20000)]
    origin: Pose


class OccupancyGrid(Message, kw_only=True):
    """The static map: row-major cells from the bottom row, 0 free, 100 occupied, -1 unknown.

    ``data`` holds one signed byte per cell.
    """

    info: MapInfo
    data: bytes
    stations: list[StationSite] = []
    spawns: list[Pose] = []


class MapRequest(Message, kw_only=True):
    """Ask the world's map queryable for the static map."""

    include_grid: bool = True


class ObstacleBrief(msgspec.Struct, kw_only=True, array_like=True):
    """A dynamic obstacle in a snapshot: id, position and radius."""

    id: Id
    x: Metres
    y: Metres
    radius: Annotated[float, msgspec.Meta(gt=0, le=100)]


class RobotBrief(msgspec.Struct, kw_only=True, array_like=True):
    """A robot in a snapshot: id, pose, battery and docked flag."""

    id: Id
    x: Metres
    y: Metres
    theta: Annotated[float, msgspec.Meta(ge=-1e3, le=1e3)]
    battery_pct: Percent
    docked: bool


class WorldSnapshot(Message, kw_only=True):
    """A compact view of everything that moves, for monitors."""

    t: SimTime
    step: Count
    robots: list[RobotBrief] = []
    obstacles: list[ObstacleBrief] = []
    #: The map's stations and their dock points (static; repeated so a monitor needs no MAP query).
    stations: list[StationSite] = []


class WorldEventKind(enum.StrEnum):
    COLLISION = "collision"
    DOCKED = "docked"
    UNDOCKED = "undocked"
    REGISTERED = "registered"
    REJECTED = "rejected"
    BATTERY_EMPTY = "battery_empty"


class WorldEvent(Message, kw_only=True):
    """Something that happened in the world: a collision, a docking, a rejected command."""

    t: SimTime
    kind: WorldEventKind
    robot: Id | None = None
    other: str = ""
    detail: str = ""


class WorldMetrics(Message, kw_only=True):
    """Totals the world reports at shutdown."""

    t: SimTime
    steps: Count
    robots: dict[str, dict[str, float]] = {}
    rejected_commands: Count = 0
    step_cpu_ms_mean: Annotated[float, msgspec.Meta(ge=0)] = 0.0
