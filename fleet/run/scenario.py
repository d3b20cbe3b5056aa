"""Scenario files for ``btfleet run``: the map, stations, robots, tasks, seed and clock of one experiment.

The dissertation's experiment (chapter 4) is the model: NR robots with NT tasks each (TNT = NR x NT) in a
50 m x 50 m area. A bare scenario is meaningful: map ``paper``, 3 robots, 2 stations, 2 tasks per
robot, lockstep. What a file leaves out is drawn from the random seed (``generate``) on free cells the
robots can reach. Every error names the file and the field, and is raised before any process starts.

```toml
map = "paper"              # built-in (paper, warehouse, office), a ROS map .yaml or a native .toml
seed = 7
clock = "lockstep"         # or "free" (then `speed` simulated seconds per wall second)
robots = 3                 # counts, used where no [[robot]] / [[station]] / [[task]] tables are given
stations = 2
tasks_per_robot = 2

[[station]]
id = "s1"
pose = [3, 5, 0]
docks = 3

[[robot]]
id = "r1"
capabilities = ["lift"]
max_v = 0.5
start = [3, 6.5, 0]
battery = { capacity_wh = 20, health = 1.0, initial_pct = 100 }

[[task]]
start = [5, 5]
goal = [40, 40]
requires = ["lift"]        # as `tasks submit --requires`; the old key `requirements` still loads
release_s = 30
subtasks = [{ kind = "go_to", x = 5, y = 5 }, { kind = "pick" }, { kind = "go_to", x = 40, y = 40 }, { kind = "drop" }]
```
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Annotated, Literal

import msgspec

from protocol.messages.common import Capability, Id, validation_reason
from protocol.messages.task import SubTask
from world_server.maps import BUILTIN

Coord = Annotated[float, msgspec.Meta(ge=-1e6, le=1e6)]
Count = Annotated[int, msgspec.Meta(ge=0, le=10000)]
Positive = Annotated[float, msgspec.Meta(gt=0, le=1e9)]

#: Built-in map names the world knows without a file (``btfleet map list``), as ``btfleet world --map`` takes them.
BUILTIN_MAPS = tuple(BUILTIN)


class ScenarioError(ValueError):
    """A scenario that cannot run, naming the file and the field."""


class Battery(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """Per-robot battery parameters; None keeps the world's map defaults."""

    capacity_wh: Annotated[float, msgspec.Meta(gt=0, le=1e6)] | None = None
    health: Annotated[float, msgspec.Meta(gt=0, le=1)] | None = None
    initial_pct: Annotated[float, msgspec.Meta(ge=0, le=100)] | None = None


class StationSpec(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """A station: where it is and how many charging docks it has."""

    id: Id
    pose: Annotated[list[Coord], msgspec.Meta(min_length=2, max_length=3)]
    docks: Annotated[int, msgspec.Meta(ge=0, le=100)] = 3


class RobotSpec(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """A robot: id, capabilities, speed limit (m/s), battery and start pose (None: at a station dock)."""

    id: Id
    capabilities: list[Capability] = []
    max_v: Annotated[float, msgspec.Meta(gt=0, le=10)] = 0.5
    battery: Battery = msgspec.field(default_factory=Battery)
    start: Annotated[list[Coord], msgspec.Meta(min_length=2, max_length=3)] | None = None


class TaskSpec(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """A task: start, goal, requirements, optional body of sub-tasks, release time and owner station."""

    start: Annotated[list[Coord], msgspec.Meta(min_length=2, max_length=2)]
    goal: Annotated[list[Coord], msgspec.Meta(min_length=2, max_length=2)]
    #: Written ``requires`` (as ``tasks submit --requires``); ``parse`` takes the old ``requirements`` too.
    requirements: list[Capability] = msgspec.field(default_factory=list, name="requires")
    priority: Annotated[int, msgspec.Meta(ge=0, le=1000)] = 0
    subtasks: list[SubTask] = []
    #: Simulated second before which the task is not auctioned.
    release_s: Annotated[float, msgspec.Meta(ge=0, le=1e9)] = 0.0
    #: The station that receives it; default the one nearest its start.
    station: Id | None = None


class RobotDefaults(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """What generated robots (``robots = N`` without tables) get."""

    capabilities: list[Capability] = []
    max_v: Annotated[float, msgspec.Meta(gt=0, le=10)] = 0.5
    battery: Battery = msgspec.field(default_factory=Battery)


class Generate(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """How generated stations and task endpoints are drawn."""

    #: Shortest straight distance between a generated task's start and goal (m).
    min_task_m: Annotated[float, msgspec.Meta(ge=0, le=1e6)] = 10.0
    #: Distance kept from anything occupied, for generated points (m).
    clearance_m: Annotated[float, msgspec.Meta(ge=0, le=100)] = 0.8
    #: Generated tasks are released this many simulated seconds apart (0: all at once).
    release_every_s: Annotated[float, msgspec.Meta(ge=0, le=1e6)] = 0.0


_ROUTER = ["btfleet", "router", "--listen", "{endpoint}"]
_WORLD = ["btfleet", "world", "--fleet", "{fleet}", "--map", "{map}", "--seed", "{seed}", "{clock}"]
_STATION = [
    "btfleet", "station", "--fleet", "{fleet}", "--id", "{id}", "--pose", "{pose}", "--docks", "{docks}",
    "--db", "{db}",
]  # fmt: skip
_ROBOT = [
    "btfleet", "robot", "--fleet", "{fleet}", "--id", "{id}", "--cid-db", "{cid_db}", "--cid-arch", "{cid_arch}",
    "{capabilities}", "--spawn", "{start}", "--max-v", "{max_v}", "{battery}", "--seed", "{seed}",
]  # fmt: skip
_READY = {"router": "router ready", "world": "world ready", "station": "station {id} ready"}


class Commands(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """Command lines per role; ``{placeholders}`` are filled per process (see docs/fleet.md)."""

    router: list[str] = msgspec.field(default_factory=lambda: list(_ROUTER))
    world: list[str] = msgspec.field(default_factory=lambda: list(_WORLD))
    station: list[str] = msgspec.field(default_factory=lambda: list(_STATION))
    robot: list[str] = msgspec.field(default_factory=lambda: list(_ROBOT))
    #: Text a role prints once it serves (``{id}`` filled in); a role not named is ready once started.
    ready: dict[str, str] = msgspec.field(default_factory=lambda: dict(_READY))


class Scenario(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """One run. Lists (``robot``, ``station``, ``task``) win over the counts next to them."""

    name: Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,40}$")] = "default"
    map: str = "paper"
    seed: Annotated[int, msgspec.Meta(ge=0, le=2**31)] = 0
    clock: Literal["lockstep", "free"] = "lockstep"
    #: What the robots drive: their world bodies directly, or through ROS 2 topics (world --ros2, docs/ros2.md).
    platform: Literal["world", "ros2"] = "world"
    #: Free clock: simulated seconds per wall second.
    speed: Annotated[float, msgspec.Meta(gt=0, le=1e6)] = 20.0
    #: The world's step = clock tick = control period (s). 0.2 s (5 Hz control) keeps lockstep runs quick;
    #: None keeps the map's (0.05 s).
    dt: Annotated[float, msgspec.Meta(gt=0, le=10)] | None = 0.2
    #: Dynamic obstacles; None keeps the map's zones.
    obstacles: Annotated[int, msgspec.Meta(ge=0, le=10000)] | None = None
    sim_time_limit_s: Positive = 3600.0
    #: Wall-clock limit of the whole run (s), a safety net.
    wall_time_limit_s: Positive = 1800.0
    #: protocol/profiles.py: btfleet's behaviour (default) or chapter 3 as written (seed), for every process.
    profile: Literal["default", "seed"] = "default"
    #: None: the profile's (default: default, seed: paper).
    cid_arch: Literal["default", "paper"] | None = None
    #: A previous run's results directory: each robot starts from its CID database there.
    cid_from: str | None = None
    #: Robots in the run: the [[robot]] tables first, then generated ones.
    robots: Count = 3
    #: Stations: the [[station]] tables first, then the map's own, then generated ones.
    stations: Count = 2
    #: Generated tasks per robot (TNT = robots x tasks_per_robot), besides the [[task]] tables.
    tasks_per_robot: Count = 2
    robot: list[RobotSpec] = []
    station: list[StationSpec] = []
    task: list[TaskSpec] = []
    robot_defaults: RobotDefaults = msgspec.field(default_factory=RobotDefaults)
    generate: Generate = msgspec.field(default_factory=Generate)
    commands: Commands = msgspec.field(default_factory=Commands)
    #: Extra environment for every child.
    env: dict[str, str] = {}
    #: Seconds between SIGTERM and SIGKILL when the run stops.
    stop_grace_s: Annotated[float, msgspec.Meta(gt=0, le=600)] = 3.0
    #: Wall seconds every robot has to register with the world.
    start_timeout_s: Annotated[float, msgspec.Meta(gt=0, le=3600)] = 60.0
    #: Where the scenario came from, for messages and relative paths (not a TOML key).
    source: str = ""


_HINTS = {
    "clock": "use lockstep or free",
    "platform": "use world or ros2",
    "cid_arch": "use default or paper",
    "profile": "use default or seed",
    "pose": "[x, y] or [x, y, theta]",
    "start": "[x, y] or [x, y, theta] for robots, [x, y] for tasks",
    "goal": "[x, y]",
    "kind": "sub-task kinds: go_to, pick, drop, wait, handover",
}


def _error(source: str, exc: msgspec.ValidationError, doc: dict | None = None) -> ScenarioError:
    """``... - at `$.robot[0].max_v``` -> ``file: robot[0].max_v: ...`` (a NaN in ``doc`` named as such)."""
    reason, _, where = validation_reason(exc, doc).partition(" - at `$")
    field = where.rstrip("`").lstrip(".")
    missing = re.search(r"missing required field `(\w+)`", reason)
    unknown = re.search(r"unknown field `(\w+)`", reason)
    if missing:
        field, reason = ".".join(p for p in (field, missing.group(1)) if p), "is required"
    elif unknown:
        field, reason = ".".join(p for p in (field, unknown.group(1)) if p), "is not a known field"
    last = re.sub(r"\[\d+\]$", "", field.rsplit(".", 1)[-1])
    hint = _HINTS.get(last)
    return ScenarioError(f"{source}: {field or '(top level)'}: {reason}{f' ({hint})' if hint else ''}")


def parse(doc: dict, source: str = "scenario", base_dir: Path | None = None) -> Scenario:
    """Check a parsed TOML document and return the scenario, or raise ``ScenarioError`` naming the field."""
    doc = dict(doc)
    # Tables without a count: the tables are the whole list (no generated extras).
    for table, count in (("robot", "robots"), ("station", "stations")):
        if isinstance(doc.get(table), list) and count not in doc:
            doc[count] = len(doc[table])
    if isinstance(doc.get("task"), list) and "tasks_per_robot" not in doc:
        doc["tasks_per_robot"] = 0
    if isinstance(doc.get("task"), list):
        doc["task"] = [_old_requirements(t, i, source) for i, t in enumerate(doc["task"])]
    try:
        sc = msgspec.convert(doc, Scenario)
    except msgspec.ValidationError as exc:
        raise _error(source, exc, doc) from None
    sc = msgspec.structs.replace(sc, source=source, map=_resolve_map(sc.map, base_dir, f"{source}: map"))
    if sc.cid_from is not None and base_dir is not None:
        sc = msgspec.structs.replace(sc, cid_from=str((base_dir / sc.cid_from).resolve()))
    check(sc)
    return sc


def _old_requirements(table, i: int, source: str):
    """A task table's ``requirements`` (the key's old name) as ``requires``."""
    if not isinstance(table, dict) or "requirements" not in table:
        return table
    if "requires" in table:
        raise ScenarioError(f"{source}: task[{i}]: give requires or requirements (its old name), not both")
    return {("requires" if k == "requirements" else k): v for k, v in table.items()}


def load(path: str | Path | None) -> Scenario:
    """The scenario in ``path``, or the embedded default when ``path`` is None."""
    if path is None:
        return parse({}, "default scenario")
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return parse(doc, str(path), path.resolve().parent)


def _resolve_map(spec: str, base_dir: Path | None, where: str) -> str:
    """A built-in name as it is, else the map file's absolute path; ``where`` names the field or option."""
    if spec in BUILTIN_MAPS:
        return spec
    path = Path(spec).expanduser()
    if not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    if path.suffix not in (".yaml", ".yml", ".toml"):
        raise ScenarioError(
            f"{where}: {spec!r} is neither a built-in map ({', '.join(BUILTIN_MAPS)}) nor a .yaml (ROS) or .toml map"
        )
    if not path.is_file():
        raise ScenarioError(f"{where}: no map file {path}")
    return str(path.resolve())


def _dupes(ids: list[str]) -> list[str]:
    return sorted({i for i in ids if ids.count(i) > 1})


def check(sc: Scenario) -> None:
    """Cross-field rules msgspec cannot express."""
    src = sc.source or "scenario"
    for count, what in (("robots", "robot"), ("stations", "station (its tasks are submitted through one)")):
        if getattr(sc, count) < 1:
            raise ScenarioError(f"{src}: {count}: {getattr(sc, count)}: a run needs at least one {what}")
    for kind, items in (("robot", sc.robot), ("station", sc.station)):
        dupes = _dupes([s.id for s in items])
        if dupes:
            raise ScenarioError(f"{src}: {kind}: duplicate id(s) {', '.join(dupes)}")
    robot_ids = {r.id for r in sc.robot}
    station_ids = {s.id for s in sc.station}
    if robot_ids & station_ids:
        raise ScenarioError(f"{src}: robot and station ids must differ: {', '.join(sorted(robot_ids & station_ids))}")
    for i, task in enumerate(sc.task):
        if sc.station and task.station is not None and task.station not in station_ids:
            raise ScenarioError(
                f"{src}: task[{i}].station: no station {task.station!r} (known: {', '.join(sorted(station_ids))})"
            )
    if sc.platform == "ros2" and sc.clock == "lockstep":
        raise ScenarioError(f'{src}: platform ros2 runs free-running (ROS 2 samples carry no step): clock = "free"')
    if sc.cid_from is not None and not Path(sc.cid_from).is_dir():
        raise ScenarioError(f"{src}: cid_from: no directory {sc.cid_from}")


def with_overrides(sc: Scenario, **overrides) -> Scenario:
    """The scenario with command-line values (None: not given) applied, checked again."""
    given = {k: v for k, v in overrides.items() if v is not None}
    for count, what in (("robots", "robot"), ("stations", "station (its tasks are submitted through one)")):
        if count in given and given[count] < 1:
            raise ScenarioError(f"--{count} {given[count]}: a run needs at least one {what}")
    if "map" in given:
        given["map"] = _resolve_map(str(given["map"]), None, "--map")
    if "cid_from" in given:
        given["cid_from"] = str(Path(given["cid_from"]).resolve())
    if "tasks_per_robot" in given:
        given["task"] = []  # --tasks-per-robot asks for generated tasks instead of the file's
    data = {**msgspec.to_builtins(sc), **given}
    try:
        out = msgspec.convert(data, Scenario)
    except msgspec.ValidationError as exc:
        raise _error(f"{sc.source or 'scenario'} (with command-line options)", exc, data) from None
    out = msgspec.structs.replace(out, source=sc.source)
    check(out)
    return out
