"""Chaos runs: ``btfleet run`` with faults from a seeded schedule, and the invariants checked at the end.

A fault spec is a list of items separated by ``;``:

- message faults, on every process's sends (``protocol.loss.MessageFaults`` behind the test-only
  ``BTFLEET_TEST_FAULTS`` switch, never a patch of Zenoh): ``loss=0.2`` (or ``drop=``), ``delay=0.1``,
  ``reorder=0.05``, ``hold=5`` (sends a delayed message waits), ``topics=announce,bid,award,ack``
  (the default: the auction keys);
- process faults at a simulated time ``T``, ``KIND[:TARGET]@T[:SECONDS]``:
  - ``kill-robot@30``: ``kill -9`` of a robot that holds a task (a seeded choice among the holders;
    ``kill-robot:r2@30`` names one);
  - ``hang-robot@20:5``: ``SIGSTOP``, then ``SIGCONT`` 5 wall seconds later;
  - ``kill-station@40:1``: ``kill -9`` of a station (``s1`` unless named), restarted on the same
    database 1 wall second later;
  - ``restart-world@50:1``: ``kill -9`` of the world, started again 1 wall second later.

At the end ``check`` tests the invariants:

- every submitted task is completed, or failed with a reason;
- no task is completed twice (neither on the wire nor in the stations' audit logs);
- no two robots hold the same task at once;
- no task is lost across a station restart;
- no process crashed except those killed on purpose.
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from protocol import keys
from protocol.loss import AUCTION_TOPICS, MessageFaults, parse_faults
from protocol.messages import RobotInfo, TaskList, TaskQuery, TaskState
from protocol.transport import Node, TransportSettings

PROCESS_FAULTS = ("kill-robot", "hang-robot", "kill-station", "restart-world")
#: Defaults of the SECONDS part: how long a robot hangs, how long a station or the world stays down.
DEFAULT_SECONDS = {"kill-robot": 0.0, "hang-robot": 5.0, "kill-station": 1.0, "restart-world": 1.0}
#: A robot fault waits this long (simulated) after its time for some robot to hold a task.
HOLDER_WAIT_S = 120.0
#: Two robots may both report a task as theirs for this long (simulated) while it changes hands.
HANDOVER_S = 6.0
HELD = (TaskState.ASSIGNED, TaskState.UNDERWAY, TaskState.TRANSFERRING)


class FaultSpecError(ValueError):
    """A fault spec that cannot be run, naming the item."""


@dataclass(frozen=True)
class ProcessFault:
    kind: str
    at: float
    seconds: float
    target: str | None = None

    def __str__(self) -> str:
        return f"{self.kind}{':' + self.target if self.target else ''}@{self.at:g}:{self.seconds:g}"


@dataclass
class FaultPlan:
    messages: dict[str, float] = field(default_factory=dict)
    topics: tuple[str, ...] = AUCTION_TOPICS
    process: list[ProcessFault] = field(default_factory=list)

    def env(self, seed: int) -> dict[str, str]:
        """The test-only switch that makes every process of the run inject the message faults."""
        if not self.messages:
            return {}
        spec = ",".join(f"{k}={v:g}" for k, v in self.messages.items())
        return {
            "BTFLEET_TEST_FAULTS": spec,
            "BTFLEET_TEST_FAULT_TOPICS": ",".join(self.topics),
            "BTFLEET_TEST_FAULT_SEED": str(seed),
        }

    def __str__(self) -> str:
        parts = [f"{k}={v:g}" for k, v in self.messages.items()]
        if self.messages and self.topics != AUCTION_TOPICS:
            parts.append(f"topics={','.join(self.topics)}")
        return "; ".join(parts + [str(f) for f in self.process]) or "none"


def parse_spec(text: str) -> FaultPlan:
    """Parse a fault spec (see the module docstring); a FaultSpecError names what is wrong."""
    plan = FaultPlan()
    messages: list[str] = []
    for item in filter(None, (t.strip() for t in text.replace("\n", ";").split(";"))):
        if item in ("none", "0"):
            continue
        if "@" in item:
            plan.process.append(_process_fault(item))
            continue
        name, sep, value = item.partition("=")
        if name == "topics" and sep:
            plan.topics = tuple(t.strip() for t in value.split(",") if t.strip())
            unknown = set(plan.topics) - {t.name for t in keys.TOPICS}
            if not plan.topics or unknown:
                raise FaultSpecError(f"fault {item!r}: unknown topic(s) {', '.join(sorted(unknown)) or '(none given)'}")
            continue
        messages.append(item.replace("loss=", "drop=", 1) if name == "loss" else item)
    try:
        plan.messages = parse_faults(",".join(messages))
        MessageFaults(**plan.messages)  # the same checks the processes will make
    except ValueError as exc:
        raise FaultSpecError(str(exc)) from None
    plan.process.sort(key=lambda f: f.at)
    return plan


def _process_fault(item: str) -> ProcessFault:
    head, _, when = item.partition("@")
    kind, _, target = head.partition(":")
    if kind not in PROCESS_FAULTS:
        raise FaultSpecError(f"fault {item!r}: unknown kind {kind!r} (use {', '.join(PROCESS_FAULTS)})")
    at_text, _, seconds_text = when.partition(":")
    try:
        at = float(at_text)
        seconds = float(seconds_text) if seconds_text else DEFAULT_SECONDS[kind]
    except ValueError:
        raise FaultSpecError(f"fault {item!r}: expected {kind}[:ID]@SIM_SECONDS[:WALL_SECONDS]") from None
    if not (0 <= at <= 1e7 and 0 <= seconds <= 3600):
        raise FaultSpecError(f"fault {item!r}: time {at:g} or duration {seconds:g} s is out of range")
    if target:
        try:
            keys.check_name("process id", target)
        except keys.KeyGrammarError as exc:
            raise FaultSpecError(f"fault {item!r}: {exc}") from None
    return ProcessFault(kind, at, seconds, target or None)


@dataclass
class Invariant:
    name: str
    held: bool
    detail: str = ""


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


def double_holders(claims: dict[str, list[tuple[str, float, float]]], grace: float = HANDOVER_S) -> list[str]:
    """Tasks two robots claimed at once for longer than ``grace`` simulated seconds."""
    bad = []
    for task, spans in claims.items():
        for i, (ra, a0, a1) in enumerate(spans):
            for rb, b0, b1 in spans[i + 1 :]:
                overlap = min(a1, b1) - max(a0, b0)
                if ra != rb and overlap > grace:
                    bad.append(f"{task}: {ra} and {rb} both held it for {overlap:.1f} s from t={max(a0, b0):.1f}")
    return bad


def chaos_runner_class():
    """The runner class (``btfleet run``'s Runner with faults); imported late, so ``btfleet --help`` stays quick."""
    from fleet.run.runner import Runner, Supervisor

    class ChaosRunner(Runner):
        """Runs a scenario like ``btfleet run`` and injects ``plan``'s faults while it runs."""

        def __init__(self, sc, results_dir: Path, plan: FaultPlan, on_update=None, on_line=None) -> None:
            self.display = on_update or (lambda state: None)
            super().__init__(sc, results_dir, on_update=self._tick, on_line=on_line)
            self.plan = plan
            self.env.update(plan.env(sc.seed))
            self.rng = random.Random(f"chaos/{sc.seed}")
            self.pending = list(plan.process)
            self.injected: list[dict[str, Any]] = []
            #: Process names killed on purpose, and robots' simulated time of death.
            self.killed: set[str] = set()
            self.robot_killed_at: dict[str, float] = {}
            #: (wall time due, process, simulated time it went down)
            self._resume: list[tuple[float, Any, float]] = []
            #: (wall time due, spec, why, simulated time it went down)
            self._restart: list[tuple[float, Any, str, float]] = []
            #: Simulated seconds processes were down or stopped: they do not count against the time limit.
            self.downtime_s = 0.0
            #: Stages of the processes started again (in ``self.sups``, so they are polled and watched).
            self._extra: list[str] = []
            self.restarts: list[dict[str, Any]] = []
            self.claims: RobotClaims | None = None
            self.final: dict[str, Any] = {}
            self.audit: dict[str, list[dict[str, Any]]] = {}

        # Hooks into the runner ---------------------------------------------------------------
        def _start(self, stage, specs, wait=True):
            super()._start(stage, specs, wait)
            if stage == "router" and self.claims is None:
                watch = Node(TransportSettings(mode="client", connect=[self.endpoint]), self.fleet, "client", "chaos")
                self.claims = RobotClaims(watch)

        def _tick(self, state) -> None:
            if self.claims is not None:
                self.claims.pump()
            if state.phase == "running":
                self._faults()
            self.display(state)

        def _sim_limit(self) -> float:
            """The scenario's limit plus the downtime so far, held while a process is still down: a
            downtime is wall seconds, and a fast simulation would otherwise end the run before it is over."""
            if self._resume or self._restart:
                return math.inf
            return self.sc.sim_time_limit_s + self.downtime_s

        def _stop_all(self):
            self._take_final()
            for _, proc, _t in self._resume:  # never leave a stopped process behind
                _signal(proc.pid, signal.SIGCONT)
            self._resume.clear()
            for stage in reversed(self._extra):  # before the router goes
                self.sups[stage].stop(self.sc.stop_grace_s)
            metrics = super()._stop_all()
            self._take_audit()
            if self.claims is not None:
                self.claims.pump()
                self.claims.node.close()
            return metrics

        # Faults ------------------------------------------------------------------------------
        def _faults(self) -> None:
            now, t = time.monotonic(), self.obs.t
            for entry in [r for r in self._resume if r[0] <= now]:
                self._resume.remove(entry)
                _signal(entry[1].pid, signal.SIGCONT)
                self.downtime_s += t - entry[2]
                self._note(t, "resumed", entry[1].spec.name)
            for entry in [r for r in self._restart if r[0] <= now]:
                self._restart.remove(entry)
                self.downtime_s += t - entry[3]
                self._relaunch(entry[1], entry[2])
            for fault in [f for f in self.pending if f.at <= t]:
                if self._inject(fault, t):
                    self.pending.remove(fault)

        def _inject(self, fault: ProcessFault, t: float) -> bool:
            if fault.kind in ("kill-robot", "hang-robot"):
                proc = self._robot(fault, t)
                if proc is None:
                    return False
                if fault.kind == "kill-robot":
                    self._kill(proc)
                    self.robot_killed_at[proc.spec.name.split("@", 1)[1]] = t
                else:
                    _signal(proc.pid, signal.SIGSTOP)
                    self._resume.append((time.monotonic() + fault.seconds, proc, t))
                robot = proc.spec.name.split("@", 1)[1]
                held = sorted(v.task_id for v in self.obs.tasks.values() if v.state in HELD and v.robot == robot)
                self._note(t, fault.kind, proc.spec.name, seconds=fault.seconds, holding=",".join(held) or "-")
                return True
            name = "world" if fault.kind == "restart-world" else f"station@{fault.target or 's1'}"
            proc = self._proc(name)
            if proc is None:
                self._note(t, fault.kind, name, skipped="no such process")
                return True
            if fault.kind == "kill-station":
                self.restarts.append({"station": name.split("@", 1)[1], "before": self._task_ids(name), "t": t})
            self._kill(proc)
            self._restart.append((time.monotonic() + fault.seconds, proc.spec, fault.kind, t))
            self._note(t, fault.kind, name, seconds=fault.seconds)
            return True

        def _robot(self, fault: ProcessFault, t: float):
            robots = self.sups["robots"].procs
            alive = {n.split("@", 1)[1]: p for n, p in robots.items() if p.state == "running" and n not in self.killed}
            if fault.target:
                return alive.get(fault.target)
            holders = sorted({v.robot for v in self.obs.tasks.values() if v.state in HELD and v.robot in alive})
            if not holders and t < fault.at + HOLDER_WAIT_S:
                return None  # wait for someone to hold a task: the fault is about a robot mid-task
            pool = holders or sorted(alive)
            return alive[self.rng.choice(pool)] if pool else None

        def _proc(self, name: str):
            for sup in self.sups.values():
                for p in sup.procs.values():
                    if (p.spec.name == name or p.spec.name.startswith(name + "~")) and p.state == "running":
                        return p
            return None

        def _kill(self, proc) -> None:
            self._expected_exit.add(proc.spec.name)
            self.killed.add(proc.spec.name)
            _signal(proc.pid, signal.SIGKILL)

        def _relaunch(self, spec, why: str) -> None:
            import msgspec

            n = len(self._extra) + 1
            base = spec.name.split("~", 1)[0]
            new = msgspec.structs.replace(spec, name=f"{base}~{n}", log=spec.log.replace(".log", f"~{n}.log"))
            sup = Supervisor([new], env=self.env, on_event=self._proc_event)
            self._extra.append(f"restart-{n}")
            self.sups[f"restart-{n}"] = sup
            sup.poll()
            self._note(self.obs.t, "restarted", new.name, after=why)

        def _note(self, t: float, what: str, name: str, **fields: Any) -> None:
            entry = {"t": round(t, 3), "fault": what, "process": name, **fields}
            self.injected.append(entry)
            self.say(f"chaos: {what} {name} at t={t:.1f}" + "".join(f" {k}={v}" for k, v in fields.items()))
            self.obs.event(t, "chaos", fault=what, process=name, wall=True, **fields)

        # What the stations know --------------------------------------------------------------
        def _task_ids(self, name: str) -> list[str]:
            return sorted(r.task.header.id for r in self._records(name.split("@", 1)[1], timeout=2.0))

        def _records(self, station: str, timeout: float = 3.0) -> list:
            for answer in self.node.query(keys.TASKS, station, TaskQuery(), timeout=timeout, role="station"):
                if isinstance(answer, TaskList):
                    return answer.tasks
            return []

        def _take_final(self) -> None:
            """Every station's records before the stop: the authoritative states and reasons."""
            if self.layout is None:
                return
            for s in self.layout.stations:
                for r in self._records(s.id):
                    self.final[r.task.header.id] = {"state": r.state.value, "robot": r.robot, "reason": r.reason}
            for r in self.restarts:
                if "after" not in r:
                    r["after"] = sorted(t for t in self.final if t.startswith(r["station"] + "-"))

        def _take_audit(self) -> None:
            """Each station's append-only event log (``btfleet tasks audit``), read after the stop."""
            if self.layout is None:
                return
            for s in self.layout.stations:
                db = self.dir / "stations" / f"{s.id}.db"
                if not db.exists():
                    continue
                cmd = [*self.aliases.get("btfleet", ["btfleet"]), "tasks", "audit", "--db", str(db), "--json"]
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=self.env)
                self.audit[s.id] = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]

    return ChaosRunner


def _signal(pid: int | None, sig: int) -> None:
    if pid is None:
        return
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def check(runner) -> list[Invariant]:
    """The invariants of a finished chaos run."""
    out = []
    ids = list(runner.task_ids)
    final = runner.final
    unfinished = [t for t in ids if final.get(t, {}).get("state") not in ("completed", "failed")]
    no_reason = [t for t in ids if final.get(t, {}).get("state") == "failed" and not final[t]["reason"]]
    done = sum(1 for t in ids if final.get(t, {}).get("state") == "completed")
    out.append(
        Invariant(
            "every task completed or failed with a reason",
            not unfinished and not no_reason,
            f"{done}/{len(ids)} completed" + (f"; not finished: {', '.join(unfinished)}" if unfinished else "")
            + (f"; failed without a reason: {', '.join(no_reason)}" if no_reason else ""),
        )
    )  # fmt: skip
    wire = collections.Counter(e["task_id"] for e in runner.obs.events if e["kind"] == "completed")
    logged = collections.Counter(
        e["task_id"] for events in runner.audit.values() for e in events if e.get("state") == "completed"
    )
    twice = sorted({t for t, n in wire.items() if n > 1} | {t for t, n in logged.items() if n > 1})
    out.append(
        Invariant(
            "no task completed twice",
            not twice and bool(runner.audit),
            f"twice: {', '.join(twice)}" if twice else f"{sum(logged.values())} completions in the audit logs",
        )
    )
    claims = runner.claims.intervals(runner.robot_killed_at) if runner.claims else {}
    doubles = double_holders(claims)
    out.append(
        Invariant(
            "no two robots hold the same task",
            not doubles and bool(claims),
            "; ".join(doubles) or f"{sum(len(v) for v in claims.values())} holding spans of {len(claims)} task(s)",
        )
    )
    lost = [(r["station"], sorted(set(r["before"]) - set(r.get("after", [])))) for r in runner.restarts]
    lost = [(s, ids_) for s, ids_ in lost if ids_]
    out.append(
        Invariant(
            "no task lost across a station restart",
            not lost,
            "; ".join(f"{s} lost {', '.join(ids_)}" for s, ids_ in lost)
            or (
                f"{sum(len(r['before']) for r in runner.restarts)} task(s) kept over {len(runner.restarts)} restart(s)"
                if runner.restarts
                else "no station restarted"
            ),
        )
    )
    crashed = [c.name for c in runner.state.crashes if c.name not in runner.killed]
    killed = ", ".join(sorted(runner.killed)) or "none"
    out.append(
        Invariant(
            "no process crashed except those killed on purpose",
            not crashed,
            f"crashed: {', '.join(crashed)}" if crashed else f"killed on purpose: {killed}",
        )
    )
    return out


def report(invariants: list[Invariant]) -> str:
    width = max(len(i.name) for i in invariants)
    return "\n".join(f"{'held  ' if i.held else 'BROKEN'}  {i.name:<{width}}  {i.detail}" for i in invariants)


def run_once(sc, results_dir: Path, plan: FaultPlan, on_line=None) -> dict[str, Any]:
    """One chaos run; the figures of its result (also written to ``chaos.json`` in the results)."""
    runner = chaos_runner_class()(sc, results_dir, plan, on_line=on_line)
    code = runner.run()
    invariants = check(runner) if runner.layout is not None else [Invariant("run set up", False, runner.ended)]
    summary = getattr(runner, "exit_summary", {}) or {}
    result = {
        "seed": sc.seed,
        "faults": str(plan),
        "ended": runner.ended,
        "exit_code": code,
        "tasks": summary.get("tasks", {}),
        "sim_time_s": summary.get("sim_time_s"),
        "wall_s": summary.get("wall_s"),
        "injected": runner.injected,
        "invariants": [{"name": i.name, "held": i.held, "detail": i.detail} for i in invariants],
        "held": all(i.held for i in invariants),
        "report": report(invariants),
    }
    results_dir.mkdir(parents=True, exist_ok=True)
    (results_dir / "chaos.json").write_text(json.dumps(result, indent=2) + "\n")
    return result
