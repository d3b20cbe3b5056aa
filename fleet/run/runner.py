"""``btfleet run``: one experiment from a scenario, as separate OS processes, observed over Zenoh.

The order matters for repeatable runs:

1. a router on a free loopback port (so runs can go side by side), then the world;
2. the world's map (MAP queryable) -> the layout: stations, robot starts and task endpoints drawn
   from the seed where the scenario gives none (``generate``); stations the map lacks are written
   into a scenario file over the map (``world.toml``) and the world is started again on it;
3. the stations, then every task submitted through its station's SUBMIT queryable with its release
   time (the station holds it until then), all before the first simulated step;
4. the robots. In lockstep the world holds step 0 until every robot and station has joined.

Then the runner only watches (``observer``) until every task is completed or failed, the simulated
time limit, a crash of the router, world or a station, or Ctrl-C/SIGTERM, stops every child (robots
first, the router last; SIGKILL after the grace period), and writes the results (``results``).
Children run under ``Supervisor`` with ``PR_SET_PDEATHSIG``, so a killed runner takes them along.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec

import robot_agent
from fleet.launch.fleetfile import default_aliases
from fleet.launch.spec import ProcessSpec, Ready
from fleet.launch.supervisor import Supervisor
from fleet.run import generate, results
from fleet.run.observer import Observer
from fleet.run.scenario import Scenario, ScenarioError
from protocol import keys
from protocol.keys import WORLD_ID
from protocol.lockstep import KEEPALIVE_S, LAG_STEPS
from protocol.messages import ErrorReply, MapRequest, OccupancyGrid, StepDone, SubmitReply, TaskState, TaskSubmission
from protocol.transport import Node, TransportSettings

STAGES = ("router", "world", "stations", "robots", "dashboard")
LOG_TAIL_LINES = 15


#: The world's default patience with a silent lockstep participant (world_server/params.py), and what a
#: run gives each of its processes instead once they are more than 20.
LOCKSTEP_TIMEOUT_S = 10.0
LOCKSTEP_TIMEOUT_PER_PROCESS_S = 0.5


class RunError(RuntimeError):
    """The run could not be set up (a process that did not start, a map that did not answer)."""


@dataclass
class Crash:
    name: str
    reason: str
    tail: list[str]


@dataclass
class RunState:
    """Everything the progress display shows."""

    scenario: Scenario
    results_dir: Path
    phase: str = "starting"
    total_tasks: int = 0
    wall_start: float = field(default_factory=time.monotonic)
    observer: Observer | None = None
    crashes: list[Crash] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def wall_s(self) -> float:
        return time.monotonic() - self.wall_start


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def log_tail(path: str | Path, lines: int = LOG_TAIL_LINES) -> list[str]:
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 16384))
            text = f.read().decode(errors="replace")
    except OSError:
        return []
    return text.splitlines()[-lines:]


def peak_rss_mb(pid: int | None) -> float | None:
    """VmHWM of ``pid`` (its peak resident set), in MB."""
    if pid is None:
        return None
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def cpu_s(pid: int | None) -> float | None:
    """User + system CPU seconds of ``pid`` so far."""
    if pid is None:
        return None
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
        fields = text[text.rindex(")") + 2 :].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _lean_robot(template: list[str], aliases: dict[str, list[str]]) -> list[str]:
    """``btfleet robot ...`` -> ``python -m robot_agent ...`` (same options, without the rest of the CLI).

    The robot's own entry point skips the whole ``btfleet`` CLI (about 10 MB less per robot); other
    commands are kept as they are.
    """
    if template[:2] != ["btfleet", "robot"] or "btfleet" not in aliases:
        return template
    return [sys.executable, "-m", robot_agent.__name__, *template[2:]]


def _expand(template: list[str], values: dict[str, str | list[str]], aliases: dict[str, list[str]]) -> list[str]:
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


class Runner:
    """One run: ``Runner(scenario, results_dir, display).run()`` returns the exit status."""

    def __init__(
        self,
        sc: Scenario,
        results_dir: Path,
        on_update: Callable[[RunState], None] | None = None,
        on_line: Callable[[str], None] | None = None,
        dashboard_port: int | None = None,
    ) -> None:
        self.sc = sc
        #: ``btfleet run --dashboard``: the port of a live dashboard started with the run (0: any free port).
        self.dashboard_port = dashboard_port
        self.dir = results_dir
        self.state = RunState(sc, results_dir)
        self.on_update = on_update or (lambda state: None)
        self.say = on_line or (lambda text: None)
        self.fleet = f"run{os.getpid()}"
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.aliases = default_aliases()
        self.env = {
            **os.environ,
            **sc.env,
            "BTFLEET_FLEET": self.fleet,
            "BTFLEET_CONNECT": self.endpoint,
            "BTFLEET_MODE": "client",
            "PYTHONUNBUFFERED": "1",
        }
        self.env.pop("BTFLEET_LISTEN", None)
        #: The robots share their planning distance fields here (robot_agent/planning/fields.py); removed at the end.
        self._field_dir: str | None = None
        self.sups: dict[str, Supervisor] = {}
        self.node: Node | None = None
        self.obs: Observer | None = None
        #: Lockstep: the last step reported done, and the stamp cut-off at which the run froze the clock.
        self._reported_step = -1
        self._reported_at = 0.0
        self._frozen_t: float | None = None
        self.layout: generate.Layout | None = None
        self.task_ids: list[str] = []
        self.rss: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self.interrupted = 0
        self.ended = ""
        self.startup: dict[str, float] = {}
        self.run_wall0: float | None = None
        self.run_end: float | None = None
        self._reported: set[str] = set()
        self._expected_exit: set[str] = set()

    # Signals -----------------------------------------------------------------------------------
    def _on_signal(self, signum, frame) -> None:
        self.interrupted += 1
        if self.interrupted > 1:
            for sup in self.sups.values():
                sup.hurry()

    # Processes ---------------------------------------------------------------------------------
    def _spec(self, name: str, role: str, values: dict[str, Any], after: list[str] | None = None) -> ProcessSpec:
        template = getattr(self.sc.commands, role)
        if role == "robot":
            template = _lean_robot(template, self.aliases)
        ready_text = self.sc.commands.ready.get(role)
        ready = Ready(line=ready_text.replace("{id}", values.get("id", "")), timeout_s=60.0) if ready_text else None
        argv = _expand(
            template,
            {
                "fleet": self.fleet,
                "endpoint": self.endpoint,
                "seed": str(self.sc.seed),
                "results": str(self.dir),
                **values,
            },
            self.aliases,
        )
        alive = None if role == "router" else f"{role}/{values.get('id', WORLD_ID)}"
        log = str(self.dir / "logs" / f"{name}.log")
        return ProcessSpec(name=name, argv=argv, log=log, group=role, after=after or [], alive=alive, ready=ready)

    def _start_dashboard(self) -> None:
        """A dashboard on 127.0.0.1 that watches this run (it only listens: it never publishes)."""
        argv = _expand(
            ["btfleet", "dashboard", "--fleet", "{fleet}", "--connect", "{endpoint}", "--port", "{port}"],
            {"fleet": self.fleet, "endpoint": self.endpoint, "port": str(self.dashboard_port)},
            self.aliases,
        )
        log = str(self.dir / "logs" / "dashboard.log")
        spec = ProcessSpec(name="dashboard", argv=argv, log=log, group="dashboard",
                           ready=Ready(line="dashboard ready", timeout_s=60.0))  # fmt: skip
        self._start("dashboard", [spec])
        url = next((line.split()[2] for line in Path(log).read_text().splitlines() if "dashboard ready" in line), "")
        self.say(f"dashboard: {url}")

    def _start(self, stage: str, specs: list[ProcessSpec], wait: bool = True) -> None:
        sup = Supervisor(specs, env=self.env, on_event=self._proc_event)
        self.sups[stage] = sup
        sup.poll()
        if wait:
            self._wait(lambda: sup.all_started(), f"{stage} to start", 90.0, sup)

    def _wait(self, done: Callable[[], bool], what: str, timeout: float, sup: Supervisor | None = None) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if self.interrupted:
                raise KeyboardInterrupt
            for s in self.sups.values():
                s.poll()
            error = sup.startup_error() if sup is not None else None
            self._check_crashes()
            if error:
                raise RunError(error)
            if self.state.crashes:
                raise RunError(f"{self.state.crashes[0].name} {self.state.crashes[0].reason} while waiting for {what}")
            if time.monotonic() > deadline:
                raise RunError(f"timed out after {timeout:g} s waiting for {what}")
            if self.obs is not None:
                self.obs.pump(0.05)
            else:
                time.sleep(0.05)
            self.on_update(self.state)

    def _proc_event(self, name: str, text: str) -> None:
        if text.startswith(("started", "ready")):
            return
        self.say(f"{name}: {text}")

    def _check_crashes(self) -> None:
        for stage, sup in self.sups.items():
            for p in sup.procs.values():
                if p.spec.name in self._reported or p.spec.name in self._expected_exit or sup.stopping:
                    continue
                if p.state in ("failed", "exited"):
                    self._reported.add(p.spec.name)
                    crash = Crash(p.spec.name, p.reason or p.state, log_tail(p.spec.log))
                    self.state.crashes.append(crash)
                    tail = "\n".join(f"    {line}" for line in crash.tail)
                    self.say(f"CRASH {crash.name} ({stage}): {crash.reason}; last lines of {p.spec.log}:\n{tail}")
                    if self.obs is not None:
                        self.obs.event(self.obs.t, "process_crash", name=crash.name, reason=crash.reason, wall=True)

    # Set-up ------------------------------------------------------------------------------------
    def _world_spec(self, map_arg: str) -> ProcessSpec:
        sc = self.sc
        n = (self.layout and len(self.layout.robots) + len(self.layout.stations)) or sc.robots + sc.stations
        n += 1  # and the runner: else its StepDone could start the clock before the last robot registers
        clock = ["--lockstep", "--expect", str(n)] if sc.clock == "lockstep" else ["--speed", f"{sc.speed:g}"]
        if sc.clock == "lockstep" and n > LOCKSTEP_TIMEOUT_S / LOCKSTEP_TIMEOUT_PER_PROCESS_S:
            # Many processes share the cores: a step that needs a second of CPU takes tens of seconds.
            clock += ["--lockstep-timeout", f"{n * LOCKSTEP_TIMEOUT_PER_PROCESS_S:g}"]
        if sc.dt is not None:
            clock += ["--dt", f"{sc.dt:g}"]
        if sc.obstacles is not None:
            clock += ["--obstacles", str(sc.obstacles)]
        return self._spec("world", "world", {"id": WORLD_ID, "map": map_arg, "clock": clock}, [])

    def _map(self, timeout: float = 30.0) -> OccupancyGrid:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.interrupted:
                raise KeyboardInterrupt
            for s in self.sups.values():
                s.poll()
            self._check_crashes()
            if self.state.crashes:
                raise RunError(f"{self.state.crashes[0].name} {self.state.crashes[0].reason} before serving its map")
            for answer in self.node.query(keys.MAP, WORLD_ID, MapRequest(), timeout=1.0, role="world"):
                if isinstance(answer, OccupancyGrid):
                    return answer
            time.sleep(0.1)
        raise RunError(f"the world's map queryable did not answer within {timeout:g} s")

    def _world_file(self, lay: generate.Layout) -> Path:
        """A scenario over the map that adds the stations the map lacks (the world docks robots there)."""
        path = self.dir / "world.toml"
        base = self.sc.map
        lines = [f"base = {json.dumps(base)}", f"name = {json.dumps(Path(base).stem + '+' + self.sc.name)}"]
        for s in lay.extra_stations():
            docks = ", ".join(f"[{x:g}, {y:g}]" for x, y in s.docks)
            lines.append(
                f'[[stations]]\nid = "{s.id}"\npose = [{s.pose[0]:g}, {s.pose[1]:g}, {s.pose[2]:g}]\n'
                f"dock_points = [{docks}]"
            )
        path.write_text("\n".join(lines) + "\n")
        return path

    def _station_specs(self, lay: generate.Layout) -> list[ProcessSpec]:
        (self.dir / "stations").mkdir(exist_ok=True)
        return [
            self._spec(
                f"station@{s.id}",
                "station",
                {
                    "id": s.id,
                    "pose": f"{s.pose[0]:g},{s.pose[1]:g},{s.pose[2]:g}",
                    "docks": str(len(s.docks)),
                    "db": str(self.dir / "stations" / f"{s.id}.db"),
                },
            )
            for s in lay.stations
        ]

    def _robot_specs(self, lay: generate.Layout) -> list[ProcessSpec]:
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
                "cid_arch": self.sc.cid_arch,
                "capabilities": ["--capabilities", ",".join(r.capabilities)] if r.capabilities else [],
                "start": f"{r.start[0]:g},{r.start[1]:g},{r.start[2]:g}",
                "max_v": f"{r.max_v:g}",
                "battery": battery,
            }
            specs.append(self._spec(f"robot@{r.id}", "robot", values))
        return specs

    def _submit(self, lay: generate.Layout) -> None:
        for task in lay.tasks:
            sub = TaskSubmission(
                start=generate.point(task.start),
                goal=generate.point(task.goal),
                requirements=task.requirements,
                priority=task.priority,
                body=task.subtasks,
                release_time=task.release_s,
                client_ref=f"{self.sc.name}-{self.sc.seed}-{task.index}",
            )
            reply = self._submit_one(task, sub)
            self.task_ids.append(reply.task_id)
            self.obs.expect_task(
                reply.task_id,
                reply.station or task.station,
                {
                    "index": task.index,
                    "start": list(task.start),
                    "goal": list(task.goal),
                    "requirements": task.requirements,
                    "release_s": task.release_s,
                },
            )
        self.state.total_tasks = len(self.task_ids)

    def _submit_one(self, task: generate.TaskPlan, sub: TaskSubmission) -> SubmitReply:
        deadline = time.monotonic() + 30.0
        last = "no answer"
        while time.monotonic() < deadline:
            if self.interrupted:
                raise KeyboardInterrupt
            for s in self.sups.values():
                s.poll()
            for answer in self.node.query(keys.SUBMIT, task.station, sub, timeout=2.0, role="station"):
                if isinstance(answer, SubmitReply) and answer.ok:
                    return answer
                if isinstance(answer, SubmitReply) and "map has not answered" not in answer.error:
                    raise ScenarioError(
                        f"{self.sc.source or 'scenario'}: task[{task.index}]"
                        f"{'.' + answer.field if answer.field else ''}: station {task.station} refused it: "
                        f"{answer.error}"
                    )
                last = answer.error if isinstance(answer, (SubmitReply, ErrorReply)) else repr(answer)
            time.sleep(0.1)
        raise RunError(f"station {task.station} did not accept task[{task.index}] within 30 s: {last}")

    def _setup(self) -> None:
        sc, st = self.sc, self.state
        t0 = time.monotonic()
        st.phase = "router"
        self._start("router", [self._spec("router", "router", {"id": "router"})])
        self.node = Node(TransportSettings(mode="client", connect=[self.endpoint]), self.fleet, "client", "runner")
        self.obs = st.observer = Observer(self.node)
        st.phase = "world"
        self._start("world", [self._world_spec(sc.map)])
        grid = self._map()
        self.layout = lay = generate.layout(sc, grid)
        if lay.extra_stations():
            st.phase = "world (with generated stations)"
            world_file = self._world_file(lay)
            self._expected_exit.add("world")
            self.sups.pop("world").stop(sc.stop_grace_s)
            self._expected_exit.discard("world")
            self._start("world", [self._world_spec(str(world_file))])
            self._map()
        self._write_layout(lay)
        self.startup["world_s"] = round(time.monotonic() - t0, 3)
        st.phase = "stations"
        self._start("stations", self._station_specs(lay))
        if self.dashboard_port is not None:
            self._start_dashboard()
        st.phase = "submitting tasks"
        self._submit(lay)
        if sc.cid_from:
            copied = results.seed_cid(Path(sc.cid_from), self.dir / "cid", [r.id for r in lay.robots])
            self.say(f"CID: {len(copied)} file(s) from {sc.cid_from}")
        (self.dir / "cid").mkdir(exist_ok=True)
        st.phase = "robots"
        t1 = time.monotonic()
        self._start("robots", self._robot_specs(lay), wait=False)
        ids = {r.id for r in lay.robots}
        self._wait(lambda: ids <= self.obs.registered, "every robot to register with the world", sc.start_timeout_s)
        self.startup["robots_registered_s"] = round(time.monotonic() - t1, 3)
        self.say(f"{len(ids)} robots registered in {self.startup['robots_registered_s']:.2f} s wall")
        st.phase = "running"
        self.run_wall0 = time.monotonic()

    def _write_layout(self, lay: generate.Layout) -> None:
        doc = {
            "fleet": self.fleet,
            "router": self.endpoint,
            "map": self.sc.map,
            "stations": [
                {"id": s.id, "pose": list(s.pose), "docks": [list(d) for d in s.docks], "in_map": s.in_map}
                for s in lay.stations
            ],
            "robots": [
                {
                    "id": r.id,
                    "capabilities": r.capabilities,
                    "max_v": r.max_v,
                    "start": list(r.start),
                    "battery": msgspec.to_builtins(r.battery),
                }
                for r in lay.robots
            ],
            "tasks": [
                {
                    "index": t.index,
                    "start": list(t.start),
                    "goal": list(t.goal),
                    "station": t.station,
                    "requirements": t.requirements,
                    "priority": t.priority,
                    "release_s": t.release_s,
                    "subtasks": msgspec.to_builtins(t.subtasks),
                }
                for t in lay.tasks
            ],
        }
        (self.dir / "layout.json").write_text(json.dumps(doc, indent=2) + "\n")

    # The run -----------------------------------------------------------------------------------
    def _sim_limit(self) -> float:
        return self.sc.sim_time_limit_s

    def _loop(self) -> None:
        sc, obs = self.sc, self.obs
        next_rss = 0.0
        wall0 = time.monotonic()
        while True:
            if self.interrupted:
                self.ended = "interrupted"
                return
            for sup in self.sups.values():
                sup.poll()
            self._check_crashes()
            # A bounded share per turn: in a bid burst of a large fleet the runner would otherwise decode
            # for longer than the world waits for its StepDone, and be evicted from lockstep.
            obs.pump(0.1, limit=2000)
            now = time.monotonic()
            if now >= next_rss:
                self._sample_rss()
                next_rss = now + 1.0
            self.on_update(self.state)
            if self._hold_clock() if sc.clock == "lockstep" else obs.finished(len(self.task_ids)):
                self.ended = "every task completed or failed"
                return
            if obs.t >= self._sim_limit():
                self.ended = f"simulated time limit ({self._sim_limit():g} s)"
                return
            if now - wall0 >= sc.wall_time_limit_s:
                self.ended = f"wall time limit ({sc.wall_time_limit_s:g} s)"
                return
            fatal = [c for c in self.state.crashes if not c.name.startswith("robot@")]
            if fatal:
                self.ended = f"{fatal[0].name} crashed"
                return
            if self.layout.robots and not any(
                p.state in ("running", "starting") for p in self.sups["robots"].procs.values()
            ):
                self.ended = "every robot is gone"
                return

    def _hold_clock(self) -> bool:
        """Lockstep: report each step done until every task is final by messages stamped two steps back.

        The runner is a lockstep participant, so when it stops reporting the world stops at a step that
        depends only on the simulation (protocol.lockstep), and the end-of-run figures are reproducible.
        """
        c = self.obs.clock
        if c is None or c.step <= self._reported_step:
            if (
                self._frozen_t is None
                and self._reported_step >= 0
                and time.monotonic() - self._reported_at > KEEPALIVE_S
            ):
                self._step_done(self._reported_step)  # Keep-alive: still decoding a burst behind the clock
            return self._frozen_t is not None
        cutoff = c.t - LAG_STEPS * c.dt
        if self.obs.finished_by(len(self.task_ids), cutoff):
            self._frozen_t = cutoff
            return True
        self._step_done(c.step)
        self._reported_step = c.step
        return False

    def _step_done(self, step: int) -> None:
        self.node.publish(keys.STEP_DONE, StepDone(participant="runner", role="client", step=step))
        self._reported_at = time.monotonic()

    def _sample_rss(self) -> None:
        """Each robot's peak RSS so far (VmHWM only grows; sampled so a robot that dies still counts), and
        every child's CPU time, to show where a run's time goes."""
        for stage, sup in self.sups.items():
            for p in sup.procs.values():
                if p.state not in ("running", "starting"):
                    continue
                cpu = cpu_s(p.pid)
                if cpu is not None:
                    self.cpu[p.spec.name] = round(cpu, 2)
                if stage == "robots":
                    mb = peak_rss_mb(p.pid)
                    if mb is not None:
                        rid = p.spec.name.split("@", 1)[1]
                        self.rss[rid] = max(self.rss.get(rid, 0.0), round(mb, 1))

    def _stop_all(self) -> dict[str, Any] | None:
        """Stop robots, stations, world, router in that order; return the world's metrics line if it printed one."""
        grace = 0.5 if self.interrupted > 1 else self.sc.stop_grace_s
        self._sample_rss()
        if self.obs is not None:
            self.obs.pump()
            self.obs.stopping = True
        metrics = None
        for stage in reversed(STAGES):
            sup = self.sups.get(stage)
            if sup is None:
                continue
            if stage == "router" and self.obs is not None:
                end = time.monotonic() + 0.3
                while time.monotonic() < end and self.obs.metrics is None:
                    self.obs.pump(0.05)
            sup.stop(grace)
            if stage == "world":
                metrics = _world_metrics(sup.procs["world"].spec.log)
        return metrics

    def run(self) -> int:
        """Set up, run, stop, write the results; the exit status (0 only when every task completed)."""
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "scenario.json").write_text(json.dumps(msgspec.to_builtins(self.sc), indent=2) + "\n")
        error: str | None = None
        code = 0
        metrics = None
        if "BTFLEET_FIELD_CACHE" not in self.env:
            self._field_dir = tempfile.mkdtemp(prefix=f"btfleet-fields-{self.fleet}-")
            self.env["BTFLEET_FIELD_CACHE"] = self._field_dir
        try:
            try:
                self._setup()
                self._loop()
            except KeyboardInterrupt:
                self.ended = "interrupted"
            except (RunError, ScenarioError) as exc:
                error = str(exc)
                self.ended = f"set-up failed: {exc}"
            self.run_end = time.monotonic()
            self.state.phase = "stopping"
            self.on_update(self.state)
            self.say(f"stopping: {self.ended}")
            metrics = self._stop_all()
        finally:
            if self._field_dir is not None:
                shutil.rmtree(self._field_dir, ignore_errors=True)
            if self.node is not None:
                if self.obs is not None:
                    self.obs.pump()
                self.node.close()
            for s, handler in old.items():
                signal.signal(s, handler)
        self.state.phase = "done"
        if self.obs is None or self.layout is None or (error and not self.task_ids):
            if error:
                self.say(f"error: {error}")
            return 2 if not self.interrupted else 130
        summary = self.summary(metrics)
        results.write_events(self.dir / "events.jsonl", self.obs.events)
        results.write_summary(self.dir / "summary.json", summary)
        self.summary_table = results.table(summary)
        if self.interrupted:
            code = 130
        elif error:
            code = 2
        elif summary["tasks"]["failed"] or summary["tasks"]["lost"] or summary["crashes"]:
            code = 1
        self.exit_summary = summary
        return code

    # Summary -----------------------------------------------------------------------------------
    def summary(self, metrics_line: dict[str, Any] | None) -> dict[str, Any]:
        obs, lay, sc = self.obs, self.layout, self.sc
        views = [obs.tasks[t] for t in self.task_ids if t in obs.tasks]
        completed = [v for v in views if v.state == TaskState.COMPLETED]
        failed = [v for v in views if v.state == TaskState.FAILED]
        per_robot_m: dict[str, float] = {}
        battery: dict[str, float] = {}
        collisions = {"wall": 0, "robot": 0, "obstacle": 0}
        robots_metrics = (obs.metrics.robots if obs.metrics else None) or (metrics_line or {}).get("robots") or {}
        for r in lay.robots:
            m = robots_metrics.get(r.id, {})
            per_robot_m[r.id] = round(float(m.get("odometer_m", 0.0)), 3)
            if "battery_pct" in m:
                battery[r.id] = round(float(m["battery_pct"]), 3)
            for kind in collisions:
                collisions[kind] += int(m.get(f"collisions_{kind}", 0))
        if not robots_metrics:  # no metrics from the world: count the collision events we heard
            collisions = {k: int(obs.collisions.get(k, 0)) for k in collisions}
        predictions = [p for v in completed if v.robot and (p := obs.prediction(v.task_id, v.robot)) is not None]
        sim_t = obs.t
        wall = self.state.wall_s
        run_wall = (self.run_end or time.monotonic()) - self.run_wall0 if self.run_wall0 else 0.0
        makespan = max((v.completed_t or 0.0 for v in completed), default=0.0)
        by_topic = obs.message_count(self._frozen_t)
        robots = {
            r.id: {
                "tasks_completed": sum(1 for v in completed if v.robot == r.id),
                "distance_m": per_robot_m[r.id],
                **({"battery_pct": battery[r.id]} if r.id in battery else {}),
                "start": list(r.start),
            }
            for r in lay.robots
        }
        return {
            "scenario": sc.name,
            "map": sc.map if sc.map in ("paper",) else Path(sc.map).name,
            "seed": sc.seed,
            "lockstep": sc.clock == "lockstep",
            "ended": self.ended,
            "tasks": {
                "total": len(self.task_ids),
                "completed": len(completed),
                "transferred": sum(1 for v in views if v.transfers),
                "failed": len(failed),
                "lost": len(self.task_ids) - len(completed) - len(failed),
            },
            "task_results": [
                {
                    "task_id": v.task_id,
                    "station": v.station,
                    "state": v.state.value,
                    "robot": v.robot,
                    "robots": v.robots,
                    "rounds": v.round,
                    "completed_t": v.completed_t,
                }
                for v in views
            ],
            "help_calls": obs.help_episodes,
            "makespan_s": round(makespan, 6),
            "sim_time_s": round(sim_t, 6),
            "distance_m": {"total": round(sum(per_robot_m.values()), 3), "per_robot": per_robot_m},
            "predictions": predictions,
            "collisions": collisions,
            "messages": {"total": sum(by_topic.values()), "by_topic": by_topic},
            "robots": robots,
            "stations": [s.id for s in lay.stations],
            "crashes": [{"name": c.name, "reason": c.reason, "log_tail": c.tail} for c in self.state.crashes],
            "wall_s": round(wall, 3),
            "sim_over_wall": round(sim_t / run_wall, 3) if run_wall > 0 else 0.0,
            "robot_peak_rss_mb": {r.id: self.rss.get(r.id) for r in lay.robots},
            "wall": {
                "startup": self.startup,
                "cpu_s": {**self.cpu, "runner": round(sum(os.times()[:2]), 2)},
            },
            "results_dir": str(self.dir),
        }


def _world_metrics(log: str) -> dict[str, Any] | None:
    for line in reversed(log_tail(log, 200)):
        _, found, rest = line.partition("world metrics ")
        if found:
            try:
                return json.loads(rest)
            except ValueError:
                return None
    return None
