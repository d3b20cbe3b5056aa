"""Process start-up of ``btfleet run``: each child's command line, and the supervisors that run them.

``Commands`` turns the scenario's command templates (``[commands]``: ``{fleet}``, ``{endpoint}``,
``{id}``, ... placeholders) into one ``ProcessSpec`` per child. ``Processes`` holds one ``Supervisor``
per stage (router, world, stations, robots, dashboard, and whatever the chaos harness starts again) and
notices the children that exited when nobody asked them to.
"""

from __future__ import annotations

import socket
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec

import robot_agent
from fleet.launch.spec import ProcessSpec, Ready
from fleet.launch.supervisor import Proc, Supervisor, log_tail
from fleet.run import generate
from fleet.run.scenario import Scenario
from protocol import profiles
from protocol.keys import WORLD_ID
from world_server.params import WorldParams

#: Stages in start order (stopped in reverse).
STAGES = ("router", "world", "stations", "robots", "dashboard")
#: What a run gives each of its processes of the world's patience with a silent lockstep participant
#: (``WorldParams.lockstep_timeout``) once there are so many that the default is shorter.
LOCKSTEP_TIMEOUT_PER_PROCESS_S = 0.5


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def lean_robot(template: list[str], aliases: dict[str, list[str]]) -> list[str]:
    """``btfleet robot ...`` -> ``python -m robot_agent ...`` (same options, without the rest of the CLI).

    The robot's own entry point skips the whole ``btfleet`` CLI (about 10 MB less per robot); other
    commands are kept as they are.
    """
    if template[:2] != ["btfleet", "robot"] or "btfleet" not in aliases:
        return template
    return [sys.executable, "-m", robot_agent.__name__, *template[2:]]


def expand(template: list[str], values: dict[str, str | list[str]], aliases: dict[str, list[str]]) -> list[str]:
    """Fill ``{name}`` placeholders; an argument that is exactly ``{name}`` with a list value becomes those args."""
    out: list[str] = []
    for i, arg in enumerate(template):
        if i == 0 and arg in aliases:
            out += aliases[arg]
            continue
        name = arg[1:-1] if arg.startswith("{") and arg.endswith("}") else None
        if name in values and isinstance(values[name], list):
            out += values[name]
            continue
        for key, value in values.items():
            if isinstance(value, str):
                arg = arg.replace("{" + key + "}", value)
        out.append(arg)
    return out


def _xyz(values: tuple[float, ...]) -> str:
    return ",".join(f"{v:g}" for v in values)


class Commands:
    """The ``ProcessSpec`` of each child of one run, from the scenario's command templates."""

    def __init__(self, sc: Scenario, fleet: str, endpoint: str, results_dir: Path, aliases: dict[str, list[str]]):
        self.sc, self.fleet, self.endpoint, self.dir, self.aliases = sc, fleet, endpoint, results_dir, aliases

    def spec(self, name: str, role: str, values: dict[str, Any], after: list[str] | None = None) -> ProcessSpec:
        template = getattr(self.sc.commands, role)
        if role == "robot":
            template = lean_robot(template, self.aliases)
        ready_text = self.sc.commands.ready.get(role)
        ready = Ready(line=ready_text.replace("{id}", values.get("id", "")), timeout_s=60.0) if ready_text else None
        common = {"fleet": self.fleet, "endpoint": self.endpoint, "seed": str(self.sc.seed), "results": str(self.dir)}
        argv = expand(template, {**common, **values}, self.aliases)
        alive = None if role == "router" else f"{role}/{values.get('id', WORLD_ID)}"
        log = str(self.dir / "logs" / f"{name}.log")
        return ProcessSpec(name=name, argv=argv, log=log, group=role, after=after or [], alive=alive, ready=ready)

    def router(self) -> ProcessSpec:
        return self.spec("router", "router", {"id": "router"})

    def world(self, map_arg: str, lay: generate.Layout | None) -> ProcessSpec:
        sc = self.sc
        n = (lay and len(lay.robots) + len(lay.stations)) or sc.robots + sc.stations
        n += 1  # and the runner: else its StepDone could start the clock before the last robot registers
        clock = ["--lockstep", "--expect", str(n)] if sc.clock == "lockstep" else ["--speed", f"{sc.speed:g}"]
        if sc.clock == "lockstep" and n * LOCKSTEP_TIMEOUT_PER_PROCESS_S > WorldParams.lockstep_timeout:
            # Many processes share the cores: a step that needs a second of CPU takes tens of seconds.
            clock += ["--lockstep-timeout", f"{n * LOCKSTEP_TIMEOUT_PER_PROCESS_S:g}"]
        if sc.dt is not None:
            clock += ["--dt", f"{sc.dt:g}"]
        if sc.obstacles is not None:
            clock += ["--obstacles", str(sc.obstacles)]
        if sc.platform == "ros2":
            clock.append("--ros2")
        return self.spec("world", "world", {"id": WORLD_ID, "map": map_arg, "clock": clock}, [])

    def stations(self, lay: generate.Layout) -> list[ProcessSpec]:
        (self.dir / "stations").mkdir(exist_ok=True)
        return [
            self.spec(
                f"station@{s.id}",
                "station",
                {"id": s.id, "pose": _xyz(s.pose), "docks": str(len(s.docks)), "db": self.station_db(s.id)},
            )
            for s in lay.stations
        ]

    def station_db(self, station: str) -> str:
        return str(self.dir / "stations" / f"{station}.db")

    def robots(self, lay: generate.Layout) -> list[ProcessSpec]:
        cid = self.dir / "cid"
        specs = []
        for r in lay.robots:
            b = r.battery
            battery = []
            for flag, value in (
                ("--battery-wh", b.capacity_wh),
                ("--battery-health", b.health),
                ("--battery-pct", b.initial_pct),
            ):
                if value is not None:
                    battery += [flag, f"{value:g}"]
            values = {
                "id": r.id,
                "cid_db": str(cid / f"{r.id}.db"),
                "cid_arch": self.sc.cid_arch or str(profiles.values(self.sc.profile, "robot")["cid_arch"]),
                "capabilities": ["--capabilities", ",".join(r.capabilities)] if r.capabilities else [],
                "start": _xyz(r.start),
                "max_v": f"{r.max_v:g}",
                "battery": battery,
            }
            spec = self.spec(f"robot@{r.id}", "robot", values)
            if self.sc.platform == "ros2":  # each robot drives its simulated body through its ROS 2 topics
                ros = ["--platform", "ros2", "--ros-namespace", f"/{r.id}", "--ros-spawn"]
                spec = msgspec.structs.replace(spec, argv=[*spec.argv, *ros])
            specs.append(spec)
        return specs

    def dashboard(self, port: int) -> ProcessSpec:
        """A dashboard on 127.0.0.1 that watches this run (it only listens: it never publishes)."""
        argv = expand(
            ["btfleet", "dashboard", "--fleet", "{fleet}", "--connect", "{endpoint}", "--port", "{port}"],
            {"fleet": self.fleet, "endpoint": self.endpoint, "port": str(port)},
            self.aliases,
        )
        log = str(self.dir / "logs" / "dashboard.log")
        return ProcessSpec(name="dashboard", argv=argv, log=log, group="dashboard",
                           ready=Ready(line="dashboard ready", timeout_s=60.0))  # fmt: skip


@dataclass
class Crash:
    name: str
    reason: str
    tail: list[str]


class Processes:
    """One ``Supervisor`` per stage, and the children that exited without being asked to (``crashes``)."""

    def __init__(self, env: dict[str, str], on_event: Callable[[str, str], None]) -> None:
        self.env = env
        self.on_event = on_event
        self.sups: dict[str, Supervisor] = {}
        self.crashes: list[Crash] = []
        #: Processes stopped or killed on purpose: their exit is no crash.
        self.expected_exit: set[str] = set()
        self._reported: set[str] = set()

    def start(self, stage: str, specs: list[ProcessSpec]) -> Supervisor:
        sup = Supervisor(specs, env=self.env, on_event=self.on_event)
        self.sups[stage] = sup
        sup.poll()
        return sup

    def poll(self) -> None:
        for sup in self.sups.values():
            sup.poll()

    def hurry(self) -> None:
        for sup in self.sups.values():
            sup.hurry()

    def procs(self) -> Iterator[tuple[str, Proc]]:
        """(stage, process) of every child, in start order."""
        for stage, sup in self.sups.items():
            for p in sup.procs.values():
                yield stage, p

    def running(self, name: str) -> Proc | None:
        """The running process called ``name``, or its latest restart (``name~N``)."""
        for _, p in self.procs():
            if (p.spec.name == name or p.spec.name.startswith(name + "~")) and p.state == "running":
                return p
        return None

    def new_crashes(self) -> list[tuple[str, Crash, str]]:
        """(stage, crash, log path) of each child that failed or exited since the last call, unless expected."""
        out = []
        for stage, sup in self.sups.items():
            for p in sup.procs.values():
                if p.spec.name in self._reported or p.spec.name in self.expected_exit or sup.stopping:
                    continue
                if p.state in ("failed", "exited"):
                    self._reported.add(p.spec.name)
                    crash = Crash(p.spec.name, p.reason or p.state, log_tail(p.spec.log))
                    self.crashes.append(crash)
                    out.append((stage, crash, p.spec.log))
        return out

    def stop_stage(self, stage: str, grace_s: float) -> None:
        """Stop ``stage`` on purpose (its exits are no crash) and forget it: a new one may take its name."""
        sup = self.sups.pop(stage)
        names = {p.spec.name for p in sup.procs.values()}
        self.expected_exit |= names
        sup.stop(grace_s)
        self.expected_exit -= names
