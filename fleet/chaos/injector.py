"""The faults of a chaos run, injected while ``btfleet run``'s ``Runner`` runs (its ``RunHooks``), and the
records the invariants are checked against (``fleet.chaos.harness.check``).

``Chaos`` sends ``SIGKILL``/``SIGSTOP`` to the runner's children at their simulated times, starts killed
stations and worlds again on their own command lines, and before the stop asks every station for its
records. ``RobotClaims`` listens to what each robot says it holds.
"""

from __future__ import annotations

import collections
import json
import math
import os
import random
import signal
import subprocess
import time
from typing import Any

import msgspec

from fleet.chaos.plan import FaultPlan, ProcessFault
from fleet.launch.spec import ProcessSpec
from fleet.launch.supervisor import Proc
from fleet.run.runner import RunHooks, Runner
from protocol import keys
from protocol.messages import RobotInfo, TaskList, TaskQuery, TaskState
from protocol.transport import Node, TransportSettings

#: A robot fault waits this long (simulated) after its time for some robot to hold a task.
HOLDER_WAIT_S = 120.0
HELD = (TaskState.ASSIGNED, TaskState.UNDERWAY, TaskState.TRANSFERRING)


class RobotClaims:
    """What robots say they hold (``RobotInfo.committed_task``), as intervals of simulated time."""

    def __init__(self, node: Node) -> None:
        self.node = node
        node.subscribe(node.keys.any_speaker(keys.ROBOT_INFO))
        #: robot -> [(t, committed task or None)] in the order heard.
        self.samples: dict[str, list[tuple[float, str | None]]] = collections.defaultdict(list)

    def pump(self) -> None:
        for env in self.node.inbox.drain():
            msg = getattr(env, "msg", None)
            if isinstance(msg, RobotInfo) and env.parts.speaker == msg.robot:
                self.samples[msg.robot].append((msg.t, msg.committed_task))

    def intervals(self, killed_at: dict[str, float]) -> dict[str, list[tuple[str, float, float]]]:
        """task -> [(robot, from, to)]: a claim lasts until the robot says otherwise (or dies)."""
        out: dict[str, list[tuple[str, float, float]]] = collections.defaultdict(list)
        for robot, samples in self.samples.items():
            samples = sorted(samples, key=lambda s: s[0])
            current, since, last = None, 0.0, 0.0
            for t, task in samples:
                if task != current:
                    if current is not None:
                        out[current].append((robot, since, t))
                    current, since = task, t
                last = t
            if current is not None:
                out[current].append((robot, since, killed_at.get(robot, last)))
        return out


def _signal(pid: int | None, sig: int) -> None:
    if pid is None:
        return
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def _robot_id(proc: Proc) -> str:
    return proc.spec.name.split("@", 1)[1]


class Chaos(RunHooks):
    """Injects ``plan``'s process faults into a run; ``Runner(..., hooks=chaos, env=plan.env(seed))``."""

    def __init__(self, plan: FaultPlan, seed: int) -> None:
        self.plan = plan
        self.rng = random.Random(f"chaos/{seed}")
        self.pending = list(plan.process)
        self.injected: list[dict[str, Any]] = []
        #: Process names killed on purpose, and robots' simulated time of death.
        self.killed: set[str] = set()
        self.robot_killed_at: dict[str, float] = {}
        #: (wall time due, process, simulated time it went down)
        self._resume: list[tuple[float, Proc, float]] = []
        #: (wall time due, spec, why, simulated time it went down)
        self._restart: list[tuple[float, ProcessSpec, str, float]] = []
        #: Simulated seconds processes were down or stopped: they do not count against the time limit.
        self.downtime_s = 0.0
        #: Stages of the processes started again (in the runner's processes, so they are polled and watched).
        self._extra: list[str] = []
        self.restarts: list[dict[str, Any]] = []
        self.claims: RobotClaims | None = None
        self.final: dict[str, Any] = {}
        self.audit: dict[str, list[dict[str, Any]]] = {}

    # The runner's hooks ----------------------------------------------------------------------------
    def started(self, run: Runner, stage: str) -> None:
        if stage == "router" and self.claims is None:
            watch = Node(TransportSettings(mode="client", connect=[run.endpoint]), run.fleet, "client", "chaos")
            self.claims = RobotClaims(watch)

    def turn(self, run: Runner) -> None:
        if self.claims is not None:
            self.claims.pump()
        if run.state.phase == "running":
            self._faults(run)

    def sim_limit(self, run: Runner, limit: float) -> float:
        """The scenario's limit plus the downtime so far, held while a process is still down: a downtime
        is wall seconds, and a fast simulation would otherwise end the run before it is over."""
        if self._resume or self._restart:
            return math.inf
        return limit + self.downtime_s

    def stopping(self, run: Runner) -> None:
        self._take_final(run)
        for _, proc, _t in self._resume:  # never leave a stopped process behind
            _signal(proc.pid, signal.SIGCONT)
        self._resume.clear()
        for stage in reversed(self._extra):  # before the router goes
            run.procs.sups[stage].stop(run.sc.stop_grace_s)

    def stopped(self, run: Runner) -> None:
        self._take_audit(run)
        if self.claims is not None:
            self.claims.pump()
            self.claims.node.close()

    # Faults ----------------------------------------------------------------------------------------
    def _faults(self, run: Runner) -> None:
        now, t = time.monotonic(), run.obs.t
        for entry in [r for r in self._resume if r[0] <= now]:
            self._resume.remove(entry)
            _signal(entry[1].pid, signal.SIGCONT)
            self.downtime_s += t - entry[2]
            self._note(run, t, "resumed", entry[1].spec.name)
        for entry in [r for r in self._restart if r[0] <= now]:
            self._restart.remove(entry)
            self.downtime_s += t - entry[3]
            self._relaunch(run, entry[1], entry[2])
        for fault in [f for f in self.pending if f.at <= t]:
            if self._inject(run, fault, t):
                self.pending.remove(fault)

    def _inject(self, run: Runner, fault: ProcessFault, t: float) -> bool:
        """Inject ``fault`` now; False when it waits (no robot holds a task yet)."""
        if fault.kind in ("kill-robot", "hang-robot"):
            proc = self._robot(run, fault, t)
            if proc is None:
                return False
            robot = _robot_id(proc)
            if fault.kind == "kill-robot":
                self._kill(run, proc)
                self.robot_killed_at[robot] = t
            else:
                _signal(proc.pid, signal.SIGSTOP)
                self._resume.append((time.monotonic() + fault.seconds, proc, t))
            held = sorted(v.task_id for v in run.obs.tasks.values() if v.state in HELD and v.robot == robot)
            self._note(run, t, fault.kind, proc.spec.name, seconds=fault.seconds, holding=",".join(held) or "-")
            return True
        name = "world" if fault.kind == "restart-world" else f"station@{fault.target or 's1'}"
        proc = run.procs.running(name)
        if proc is None:
            self._note(run, t, fault.kind, name, skipped="no such process")
            return True
        if fault.kind == "kill-station":
            station = name.split("@", 1)[1]
            self.restarts.append({"station": station, "before": self._task_ids(run, station), "t": t})
        self._kill(run, proc)
        self._restart.append((time.monotonic() + fault.seconds, proc.spec, fault.kind, t))
        self._note(run, t, fault.kind, name, seconds=fault.seconds)
        return True

    def _robot(self, run: Runner, fault: ProcessFault, t: float) -> Proc | None:
        robots = run.procs.sups["robots"].procs
        alive = {n.split("@", 1)[1]: p for n, p in robots.items() if p.state == "running" and n not in self.killed}
        if fault.target:
            return alive.get(fault.target)
        holders = sorted({v.robot for v in run.obs.tasks.values() if v.state in HELD and v.robot in alive})
        if not holders and t < fault.at + HOLDER_WAIT_S:
            return None  # wait for someone to hold a task: the fault is about a robot mid-task
        pool = holders or sorted(alive)
        return alive[self.rng.choice(pool)] if pool else None

    def _kill(self, run: Runner, proc: Proc) -> None:
        run.procs.expected_exit.add(proc.spec.name)
        self.killed.add(proc.spec.name)
        _signal(proc.pid, signal.SIGKILL)

    def _relaunch(self, run: Runner, spec: ProcessSpec, why: str) -> None:
        n = len(self._extra) + 1
        base = spec.name.split("~", 1)[0]
        new = msgspec.structs.replace(spec, name=f"{base}~{n}", log=spec.log.replace(".log", f"~{n}.log"))
        self._extra.append(f"restart-{n}")
        run.procs.start(f"restart-{n}", [new])
        self._note(run, run.obs.t, "restarted", new.name, after=why)

    def _note(self, run: Runner, t: float, what: str, name: str, **fields: Any) -> None:
        entry = {"t": round(t, 3), "fault": what, "process": name, **fields}
        self.injected.append(entry)
        run.say(f"chaos: {what} {name} at t={t:.1f}" + "".join(f" {k}={v}" for k, v in fields.items()))
        run.obs.event(t, "chaos", fault=what, process=name, wall=True, **fields)

    # What the stations know ------------------------------------------------------------------------
    def _task_ids(self, run: Runner, station: str) -> list[str]:
        return sorted(r.task.header.id for r in _records(run.node, station, timeout=2.0))

    def _take_final(self, run: Runner) -> None:
        """Every station's records before the stop: the authoritative states and reasons."""
        if run.layout is None:
            return
        for s in run.layout.stations:
            for r in _records(run.node, s.id):
                self.final[r.task.header.id] = {"state": r.state.value, "robot": r.robot, "reason": r.reason}
        for r in self.restarts:
            if "after" not in r:
                r["after"] = sorted(t for t in self.final if t.startswith(r["station"] + "-"))

    def _take_audit(self, run: Runner) -> None:
        """Each station's append-only event log (``btfleet tasks audit``), read after the stop."""
        if run.layout is None:
            return
        for s in run.layout.stations:
            db = run.commands.station_db(s.id)
            if not os.path.exists(db):
                continue
            cmd = [*run.aliases.get("btfleet", ["btfleet"]), "tasks", "audit", "--db", db, "--json"]
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=run.env)
            self.audit[s.id] = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def _records(node: Node, station: str, timeout: float = 3.0) -> list:
    for answer in node.query(keys.TASKS, station, TaskQuery(), timeout=timeout, role="station"):
        if isinstance(answer, TaskList):
            return answer.tasks
    return []
