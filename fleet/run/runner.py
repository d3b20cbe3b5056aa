"""``btfleet run``: one experiment from a scenario, as separate OS processes, observed over Zenoh.

The order matters for repeatable runs:

1. a router on a free loopback port (so runs can go side by side), then the world;
2. the world's map (MAP queryable) -> the layout: stations, robot starts and task endpoints drawn
   from the random seed where the scenario gives none (``generate``); stations the map lacks are written
   into a scenario file over the map (``world.toml``) and the world is started again on it;
3. the stations, then every task submitted through its station's SUBMIT queryable with its release
   time (the station holds it until then), all before the first simulated step;
4. the robots. In lockstep the world holds step 0 until every robot and station has joined.

Then the runner only watches (``observer``) until every task is completed or failed, the simulated
time limit, a crash of the router, world or a station, or Ctrl-C/SIGTERM, stops every child (robots
first, the router last; SIGKILL after the grace period), and writes the results (``results``). With
``keep_dashboard`` the dashboard and the router outlive the rest until ``linger()``: the dashboard goes on
serving the final state. Children run under ``Supervisor`` with ``PR_SET_PDEATHSIG``, so a killed runner
takes them along. The inputs were checked before (``preflight``); a set-up that fails all the same ends
with one error naming the child's own last words (``error``), and marks the directory ``failed-start.txt``.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec

from fleet.launch.fleetfile import default_aliases
from fleet.launch.spec import ProcessSpec
from fleet.launch.supervisor import last_words
from fleet.run import generate, results, summary, world_map
from fleet.run.observer import Observer
from fleet.run.procs import STAGES, Commands, Crash, Processes, free_port, log_tail
from fleet.run.sampling import Sampler
from fleet.run.scenario import Scenario, ScenarioError
from fleet.run.submit import SubmitError, submit_all
from protocol import profiles
from protocol.lockstep import LAG_STEPS, Participant
from protocol.transport import Node, TransportSettings


class RunError(RuntimeError):
    """The run could not be set up (a process that did not start, a map that did not answer)."""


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
    #: Monotonic seconds when every robot had registered and when the run stopped: the span of the rate.
    run_start: float | None = None
    run_end: float | None = None

    @property
    def wall_s(self) -> float:
        return time.monotonic() - self.wall_start

    @property
    def run_wall_s(self) -> float:
        """Wall seconds since every robot registered (to the stop, once stopped)."""
        return 0.0 if self.run_start is None else (self.run_end or time.monotonic()) - self.run_start


class RunHooks:
    """What a caller may add to a run (the chaos harness does); each hook is called at its moment and
    does nothing here."""

    def started(self, run: Runner, stage: str) -> None:
        """``stage``'s processes were started (the router's first: the fleet can be reached)."""

    def turn(self, run: Runner) -> None:
        """Each turn of the set-up waits and of the run loop, before the display is updated."""

    def sim_limit(self, run: Runner, limit: float) -> float:
        """The simulated time limit of the run, given the scenario's."""
        return limit

    def stopping(self, run: Runner) -> None:
        """The run ended; every process still runs."""

    def stopped(self, run: Runner) -> None:
        """Every process was stopped; the runner's node is still open."""


class Runner:
    """One run: ``Runner(scenario, results_dir, display).run()`` returns the exit status."""

    def __init__(
        self,
        sc: Scenario,
        results_dir: Path,
        on_update: Callable[[RunState], None] | None = None,
        on_line: Callable[[str], None] | None = None,
        dashboard_port: int | None = None,
        hooks: RunHooks | None = None,
        env: dict[str, str] | None = None,
        keep_dashboard: bool = False,
    ) -> None:
        self.sc = sc
        #: ``btfleet run --dashboard``: the port of a live dashboard started with the run (0: any free port).
        self.dashboard_port = dashboard_port
        #: Keep the dashboard (and the router it listens through) after a finished run, until ``linger()``.
        self.keep_dashboard = keep_dashboard and dashboard_port is not None
        self.dashboard_url = ""
        #: The run is over and the dashboard still serves it, until ``linger()`` returns.
        self.lingering = False
        #: Why the set-up failed (one line), or None.
        self.error: str | None = None
        self.dir = results_dir
        self.state = RunState(sc, results_dir)
        self.on_update = on_update or (lambda state: None)
        self.say = on_line or (lambda text: None)
        self.hooks = hooks or RunHooks()
        self.fleet = f"run{os.getpid()}"
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.aliases = default_aliases()
        self.env = {
            **os.environ,
            **sc.env,
            **(env or {}),
            "BTFLEET_FLEET": self.fleet,
            "BTFLEET_CONNECT": self.endpoint,
            "BTFLEET_MODE": "client",
            "PYTHONUNBUFFERED": "1",
            profiles.ENV: sc.profile,  # stations and robots take their knobs from it (docs/profiles.md)
        }
        self.env.pop("BTFLEET_LISTEN", None)
        self.commands = Commands(sc, self.fleet, self.endpoint, results_dir, self.aliases)
        self.procs = Processes(self.env, self._proc_event)
        self.procs.crashes = self.state.crashes
        #: The robots share their planning distance fields here (robot_agent/planning/fields.py); removed at the end.
        self._field_dir: str | None = None
        self.node: Node | None = None
        self.obs: Observer | None = None
        #: Lockstep: the runner's StepDone reports, and the stamp cut-off at which the run froze the clock.
        self.steps: Participant | None = None
        self._frozen_t: float | None = None
        self.layout: generate.Layout | None = None
        self.task_ids: list[str] = []
        self.sampler = Sampler()
        self.interrupted = 0
        self.ended = ""
        self.startup: dict[str, float] = {}

    # Signals and children ------------------------------------------------------------------------
    def _on_signal(self, signum, frame) -> None:
        self.interrupted += 1
        if self.interrupted > 1:
            self.procs.hurry()

    def _proc_event(self, name: str, text: str) -> None:
        if text.startswith(("started", "ready")):
            return
        self.say(f"{name}: {text}")

    def _update(self) -> None:
        self.hooks.turn(self)
        self.on_update(self.state)

    def _poll(self) -> None:
        """One look at the children; a signal interrupts whatever waits."""
        if self.interrupted:
            raise KeyboardInterrupt
        self.procs.poll()

    def _check_crashes(self) -> None:
        for stage, crash, log in self.procs.new_crashes():
            if self.state.run_start is not None:  # during the set-up the error says it, in one line
                tail = "\n".join(f"    {line}" for line in crash.tail)
                self.say(f"CRASH {crash.name} ({stage}): {crash.reason}; last lines of {log}:\n{tail}")
            if self.obs is not None:
                self.obs.event(self.obs.t, "process_crash", name=crash.name, reason=crash.reason, wall=True)

    def _raise_on_crash(self, what: str) -> None:
        self._check_crashes()
        if self.state.crashes:
            crash = self.state.crashes[0]
            said = last_words(crash.tail)
            raise RunError(f"{crash.name} {crash.reason} {what}" + (f": {said}" if said else ""))

    def start(self, stage: str, specs: list[ProcessSpec], wait: bool = True) -> None:
        """Start ``specs`` as the processes of ``stage`` (and, with ``wait``, wait until they started)."""
        sup = self.procs.start(stage, specs)
        if wait:
            self._wait(lambda: sup.all_started(), f"{stage} to start", 90.0, lambda: self._startup_error(sup))
        self.hooks.started(self, stage)

    @staticmethod
    def _startup_error(sup) -> str | None:
        """The supervisor's start-up error and, after it, what the failed process said last."""
        problem = sup.startup_error()
        failed = next((p for p in sup.procs.values() if p.state == "failed"), None)
        said = last_words(log_tail(failed.spec.log)) if problem and failed else ""
        return f"{problem}: {said}" if said else problem

    def _wait(
        self, done: Callable[[], bool], what: str, timeout: float, error: Callable[[], str | None] = lambda: None
    ) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            self._poll()
            problem = error()
            self._check_crashes()
            if problem:
                raise RunError(problem)
            self._raise_on_crash(f"while waiting for {what}")
            if time.monotonic() > deadline:
                raise RunError(f"timed out after {timeout:g} s waiting for {what}")
            if self.obs is not None:
                self.obs.pump(0.05)
            else:
                time.sleep(0.05)
            self._update()

    # Set-up ------------------------------------------------------------------------------------
    def _map(self):
        def poll() -> None:
            self._poll()
            self._raise_on_crash("before serving its map")

        return world_map.fetch(self.node, poll)

    def _start_dashboard(self) -> None:
        spec = self.commands.dashboard(self.dashboard_port)
        self.start("dashboard", [spec])
        lines = Path(spec.log).read_text().splitlines()
        self.dashboard_url = url = next((line.split()[2] for line in lines if "dashboard ready" in line), "")
        self.say(f"dashboard: {url}")

    def _setup(self) -> None:
        sc, st = self.sc, self.state
        t0 = time.monotonic()
        st.phase = "router"
        self.start("router", [self.commands.router()])
        self.node = Node(TransportSettings(mode="client", connect=[self.endpoint]), self.fleet, "client", "runner")
        self.steps = Participant(self.node, "runner", "client")
        self.obs = st.observer = Observer(self.node)
        st.phase = "world"
        self.start("world", [self.commands.world(sc.map, None)])
        self.layout = lay = generate.layout(sc, self._map())
        if lay.extra_stations():
            st.phase = "world (with generated stations)"
            world_file = world_map.world_file(self.dir / "world.toml", sc.map, sc.name, lay)
            self.procs.stop_stage("world", sc.stop_grace_s)
            self.start("world", [self.commands.world(str(world_file), lay)])
            self._map()
        results.write_layout(self.dir / "layout.json", self.fleet, self.endpoint, sc.map, lay)
        self.startup["world_s"] = round(time.monotonic() - t0, 3)
        st.phase = "stations"
        self.start("stations", self.commands.stations(lay))
        if self.dashboard_port is not None:
            self._start_dashboard()
        st.phase = "submitting tasks"
        self.task_ids = submit_all(self.node, sc, lay, self.obs, self._poll)
        st.total_tasks = len(self.task_ids)
        if sc.cid_from:
            copied = results.seed_cid(Path(sc.cid_from), self.dir / "cid", [r.id for r in lay.robots])
            self.say(f"CID: {len(copied)} file(s) from {sc.cid_from}")
        (self.dir / "cid").mkdir(exist_ok=True)
        st.phase = "robots"
        t1 = time.monotonic()
        self.start("robots", self.commands.robots(lay), wait=False)
        ids = {r.id for r in lay.robots}
        self._wait(lambda: ids <= self.obs.registered, "every robot to register with the world", sc.start_timeout_s)
        self.startup["robots_registered_s"] = round(time.monotonic() - t1, 3)
        self.say(f"{len(ids)} robots registered in {self.startup['robots_registered_s']:.2f} s wall")
        st.phase = "running"
        st.run_start = time.monotonic()

    # The run -----------------------------------------------------------------------------------
    def _loop(self) -> None:
        obs = self.obs
        next_rss = 0.0
        wall0 = time.monotonic()
        while True:
            if self.interrupted:
                self.ended = "interrupted"
                return
            self.procs.poll()
            self._check_crashes()
            # A bounded share per turn: in a bid burst of a large fleet the runner would otherwise decode
            # for longer than the world waits for its StepDone, and be evicted from lockstep.
            obs.pump(0.1, limit=2000)
            now = time.monotonic()
            if now >= next_rss:
                self.sampler.sample(self.procs.procs())
                next_rss = now + 1.0
            self._update()
            self.ended = self._end_reason(now - wall0)
            if self.ended:
                return

    def _end_reason(self, wall_s: float) -> str:
        """Why the run ends now, or "" while it goes on."""
        sc, obs = self.sc, self.obs
        if self._hold_clock() if sc.clock == "lockstep" else obs.finished(len(self.task_ids)):
            return "every task completed or failed"
        limit = self.hooks.sim_limit(self, sc.sim_time_limit_s)
        if obs.t >= limit:
            return f"simulated time limit ({limit:g} s)"
        if wall_s >= sc.wall_time_limit_s:
            return f"wall time limit ({sc.wall_time_limit_s:g} s)"
        fatal = [c for c in self.state.crashes if not c.name.startswith("robot@")]
        if fatal:
            return f"{fatal[0].name} crashed"
        if self.layout.robots and not any(
            p.state in ("running", "starting") for p in self.procs.sups["robots"].procs.values()
        ):
            return "every robot is gone"
        return ""

    def _hold_clock(self) -> bool:
        """Lockstep: report each step done until every task is final by messages stamped two steps back.

        The runner is a lockstep participant, so when it stops reporting the world stops at a step that
        depends only on the simulation (protocol.lockstep), and the end-of-run figures are reproducible.
        """
        c = self.obs.clock
        if c is None or not self.steps.fresh(c.step):
            if self._frozen_t is None:
                self.steps.keep_alive()  # still decoding a burst behind the clock
            return self._frozen_t is not None
        cutoff = c.t - LAG_STEPS * c.dt
        if self.obs.finished_by(len(self.task_ids), cutoff):
            self._frozen_t = cutoff
            return True
        self.steps.done(c.step)
        return False

    def _stop_all(self) -> dict[str, Any] | None:
        """Stop robots, stations, world, router in that order; return the world's metrics line if it printed one.

        A finished run with ``keep_dashboard`` keeps the dashboard and the router for ``linger()``.
        """
        grace = 0.5 if self.interrupted > 1 else self.sc.stop_grace_s
        self.sampler.sample(self.procs.procs())
        if self.obs is not None:
            self.obs.pump()
            self.obs.stopping = True
        metrics = None
        dash = self.procs.sups.get("dashboard")
        serving = dash is not None and any(p.state == "running" for p in dash.procs.values())
        self.lingering = self.keep_dashboard and serving and not (self.interrupted or self.error)
        for stage in reversed(STAGES):
            sup = self.procs.sups.get(stage)
            if sup is None:
                continue
            if stage == "router" and self.obs is not None:
                end = time.monotonic() + 0.3
                while time.monotonic() < end and self.obs.metrics is None:
                    self.obs.pump(0.05)
            if self.lingering and stage in ("dashboard", "router"):
                continue
            sup.stop(grace)
            if stage == "world":
                metrics = summary.world_metrics(sup.procs["world"].spec.log)
        return metrics

    def run(self) -> int:
        """Set up, run, stop, write the results; the exit status (0 only when every task completed)."""
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "scenario.json").write_text(json.dumps(msgspec.to_builtins(self.sc), indent=2) + "\n")
        error: str | None = None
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
            except (RunError, world_map.MapError, SubmitError, ScenarioError) as exc:
                error = self.error = str(exc)
                self.ended = f"set-up failed: {exc}"
                results.write_failed_start(self.dir, error)
            if self.state.run_start is not None:
                self.state.run_end = time.monotonic()
            self.state.phase = "stopping"
            self._update()
            self.say(f"stopping: {'set-up failed (the error follows)' if error else self.ended}")
            self.hooks.stopping(self)
            metrics = self._stop_all()
            self.hooks.stopped(self)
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
            return 2 if not self.interrupted else 130
        return self._write_results(metrics, error)

    def linger(self, seconds: float | None) -> None:
        """After ``run()`` with ``keep_dashboard``: the dashboard serves the final state for ``seconds`` (None:
        until Ctrl-C or SIGTERM, or until it exits), then it and the router stop."""
        if not self.lingering:
            return
        self.interrupted = 0
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            end = None if seconds is None else time.monotonic() + seconds
            sup = self.procs.sups["dashboard"]
            while not self.interrupted and (end is None or time.monotonic() < end):
                sup.poll()
                if not any(p.state == "running" for p in sup.procs.values()):
                    self.say("dashboard: it exited")
                    break
                time.sleep(0.1)
        finally:
            self.lingering = False
            for stage in ("dashboard", "router"):
                self.procs.sups[stage].stop(0.5 if self.interrupted > 1 else self.sc.stop_grace_s)
            for s, handler in old.items():
                signal.signal(s, handler)

    def _write_results(self, metrics: dict[str, Any] | None, error: str | None) -> int:
        """events.jsonl and summary.json; the exit status they mean."""
        s = self.exit_summary = self.summary(metrics)
        results.write_events(self.dir / "events.jsonl", self.obs.events)
        results.write_summary(self.dir / "summary.json", s)
        self.summary_table = results.table(s)
        if self.interrupted:
            return 130
        if error:
            return 2
        return 1 if s["tasks"]["failed"] or s["tasks"]["lost"] or s["crashes"] else 0

    def summary(self, metrics_line: dict[str, Any] | None) -> dict[str, Any]:
        st = self.state
        wall = summary.WallFigures(st.wall_s, st.run_wall_s, self.startup, self.sampler.cpu, self.sampler.rss)
        return summary.summary(
            sc=self.sc,
            lay=self.layout,
            obs=self.obs,
            task_ids=self.task_ids,
            ended=self.ended,
            crashes=self.state.crashes,
            wall=wall,
            frozen_t=self._frozen_t,
            metrics_line=metrics_line,
            results_dir=self.dir,
        )
