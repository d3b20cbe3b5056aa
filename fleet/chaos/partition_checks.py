"""What must hold after a run over namespace hosts (``fleet/chaos/hosts.py``), checked from the stations'
stores (their audit logs and final records) and the events heard on host A.

``Reports`` records, on host A, every robot's progress reports and task status and every acknowledgement,
with the simulated time stamped in each message, so a late re-send still counts at its own time.

``check`` adds to the chaos harness's invariants:

1. **every task completed exactly once**: the station's record says completed, its audit log has one
   completion, and one robot reported it completed (on the wire and in the robots' own logs);
2. **no two robots held the same task at the same simulated time**: the robots' claims
   (``RobotInfo.committed_task``) as spans; a robot silent for longer than the lease is taken to hold
   nothing from then on, which invariant 4 checks against its own log; and no robot advanced a task (a
   sub-task done, or completed) in a round older than one its station had announced by then;
3. **no award accepted after its task was re-auctioned**: every time a station's record makes a robot the
   holder, that robot accepted (or reported in) the task's latest announced round;
4. **a partitioned robot stops and holds**: every robot that held a task when its host was cut off for
   longer than the lease logged that it held (no sub-task steps) and that its station answered, and
   advanced nothing in between;
5. **convergence**: after each outage every robot of that host is heard again, and what it claims
   agrees with its station's record, within ``CONVERGE_PROTOCOL_S`` simulated seconds of its first word
   after the heal. The time until that first word (the link's recovery) is measured and reported.
"""

from __future__ import annotations

import collections
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fleet.chaos.harness import Invariant, double_holders
from protocol import keys
from protocol.lease import LEASE_S
from protocol.messages import AwardAck, TaskProgress, TaskStatus
from protocol.transport import Node

#: Once a robot of a healed host is heard again, it must agree with its station's record within this many
#: simulated seconds: the lease, the station's status period (2 s) twice, the robot's info period, 4 s to spare.
#: How long it takes to be heard again is the link's and the machine's (TCP's retransmission back-off after an
#: outage is wall time, so it counts ``--speed`` times): measured and reported, not bounded.
CONVERGE_PROTOCOL_S = LEASE_S + 10.0
HELD = ("assigned", "underway", "transferring")
_HOLD = re.compile(r"lease: holding (\S+) round (\d+) at t=([\d.]+)")
_ANSWER = re.compile(r"lease: (\S+) answered for (\S+) at t=([\d.]+): (\w+)")
_COMPLETED = re.compile(r" robot \S+: (\S+) completed$")


@dataclass(frozen=True)
class Report:
    t: float
    robot: str
    task: str
    round: int
    state: str
    done: int


class Reports:
    """Every progress report, robot task status and acknowledgement heard on host A."""

    def __init__(self, node: Node) -> None:
        self.node = node
        k = node.keys
        node.subscribe([k.any_speaker(keys.PROGRESS), k.any_speaker(keys.TASK_STATUS, role="robot"),
                        k.any_speaker(keys.AWARD_ACK)])  # fmt: skip
        self.reports: set[Report] = set()
        self.acks: set[tuple[str, int, str, float]] = set()

    def pump(self) -> None:
        for env in self.node.inbox.drain():
            msg = getattr(env, "msg", None)
            if isinstance(msg, TaskProgress):
                done = sum(1 for s in msg.body if s.done)
                self.reports.add(Report(msg.t, msg.robot, msg.task_id, msg.round, msg.state.value, done))
            elif isinstance(msg, TaskStatus) and msg.robot:
                self.reports.add(Report(msg.t, msg.robot, msg.task_id, msg.round, msg.state.value, msg.done_subtasks))
            elif isinstance(msg, AwardAck) and msg.accept:
                self.acks.add((msg.auction_id.rpartition("/r")[0], msg.round, msg.robot, msg.t))

    def close(self) -> None:
        self.pump()
        self.node.close()


def _audit(chaos) -> list[dict[str, Any]]:
    return sorted((e for events in chaos.audit.values() for e in events), key=lambda e: (e["t"], e.get("id", 0)))


def announced_rounds(audit: list[dict[str, Any]]) -> dict[str, list[tuple[float, int]]]:
    """task -> [(t, round)] of each round its station announced."""
    out: dict[str, list[tuple[float, int]]] = collections.defaultdict(list)
    for e in audit:
        if e["state"] == "auctioning" and "announced" in e["reason"]:
            out[e["task_id"]].append((e["t"], e["round"]))
    return out


def latest_round(rounds: list[tuple[float, int]], t: float) -> int:
    return max((r for at, r in rounds if at <= t + 1e-9), default=0)


def robot_logs(run_dir: Path) -> dict[str, str]:
    return {p.stem.split("@", 1)[1].split("~", 1)[0]: p.read_text(errors="replace")
            for p in sorted((run_dir / "logs").glob("robot@*.log"))}  # fmt: skip


def work(reports: list[Report]) -> list[Report]:
    """The reports that advanced a task: completed, or more sub-tasks done than that robot reported before."""
    best: dict[tuple[str, str], int] = {}
    out = []
    for r in sorted(reports, key=lambda r: r.t):
        key = (r.robot, r.task)
        if r.state == "completed" or r.done > best.get(key, 0):
            out.append(r)
        best[key] = max(best.get(key, 0), r.done)
    return out


def _exactly_once(run, chaos, reports: list[Report], logs: dict[str, str], audit) -> Invariant:
    problems = []
    completions = collections.Counter(e["task_id"] for e in audit if e["state"] == "completed")
    by_wire: dict[str, set[str]] = collections.defaultdict(set)
    for r in reports:
        if r.state == "completed":
            by_wire[r.task].add(r.robot)
    by_log: dict[str, set[str]] = collections.defaultdict(set)
    for robot, text in logs.items():
        for line in text.splitlines():
            m = _COMPLETED.search(line)
            if m:
                by_log[m.group(1)].add(robot)
    for task in run.task_ids:
        final = chaos.final.get(task, {})
        n = completions.get(task, 0)
        if final.get("state") != "completed" or n != 1:
            problems.append(f"{task}: {final.get('state', 'no record')}, {n} completion(s) in the audit log")
        for where, seen in (("on the wire", by_wire[task]), ("in the robots' logs", by_log[task])):
            if len(seen) != 1 or (final.get("robot") and seen != {final["robot"]}):
                problems.append(f"{task}: completed by {', '.join(sorted(seen)) or 'nobody'} {where}, "
                                f"the record says {final.get('robot')}")  # fmt: skip
    detail = "; ".join(problems) or f"{len(run.task_ids)} task(s), each completed once, by the robot of its record"
    return Invariant("every task completed exactly once", not problems and bool(run.task_ids), detail)


def holding_spans(samples: dict[str, list[tuple[float, str | None]]], gap: float, info_s: float = 2.0):
    """task -> [(robot, from, to)] from the robots' claims; a silence longer than ``gap`` ends a span one
    info period after the last word before it (by the lease rule the robot held nothing after that)."""
    out: dict[str, list[tuple[str, float, float]]] = collections.defaultdict(list)
    for robot, heard in samples.items():
        current, since, last = None, 0.0, 0.0
        for t, task in sorted(heard, key=lambda s: s[0]):
            if current is not None and (task != current or t - last > gap):
                out[current].append((robot, since, min(t, last + info_s) if t - last > gap else t))
                current = None
            if task is not None and current is None:
                since = t
            current, last = task, t
        if current is not None:
            out[current].append((robot, since, last))
    return out


def _no_double_holders(run, chaos, reports: list[Report], rounds) -> Invariant:
    spans = holding_spans(chaos.claims.samples if chaos.claims else {}, gap=LEASE_S)
    problems = double_holders(spans)
    for r in work(reports):
        newer = latest_round(rounds.get(r.task, []), r.t)
        if r.round < newer:
            problems.append(f"{r.robot} advanced {r.task} ({r.state}, {r.done} done) in round {r.round} at "
                            f"t={r.t:.1f}, after its station had announced round {newer}")  # fmt: skip
    n = sum(len(v) for v in spans.values())
    detail = "; ".join(problems) or f"{n} holding span(s) of {len(spans)} task(s); no work in a superseded round"
    return Invariant("no two robots held a task at the same simulated time", not problems and bool(spans), detail)


def _no_stale_award(audit, rounds, acks, reports: list[Report]) -> Invariant:
    problems = []
    previous: dict[str, tuple[str, str | None]] = {}
    took = 0
    for e in audit:
        task, state, robot = e["task_id"], e["state"], e.get("robot")
        before = previous.get(task, ("", None))
        previous[task] = (state, robot)
        if state not in HELD or (before[0] in HELD and before[1] == robot):
            continue
        took += 1
        newest = latest_round(rounds.get(task, []), e["t"])
        accepted = {r for t_, r, who, _ in acks if t_ == task and who == robot}
        reported = {r.round for r in reports if r.task == task and r.robot == robot}
        if newest and newest not in accepted | reported and not any(r > newest for r in accepted | reported):
            problems.append(f"{task}: {robot} became the holder at t={e['t']:.1f} ({e['reason']}) but accepted "
                            f"only round(s) {sorted(accepted) or '-'} after round {newest} was announced")  # fmt: skip
    detail = "; ".join(problems) or f"{took} hand-over(s), each to a robot that accepted the latest round"
    return Invariant("no award accepted after its task was re-auctioned", not problems, detail)


def holds(logs: dict[str, str]) -> dict[str, list[dict[str, Any]]]:
    """robot -> [{task, round, t, answered_t, outcome}] from its own ``lease:`` log lines."""
    out: dict[str, list[dict[str, Any]]] = collections.defaultdict(list)
    for robot, text in logs.items():
        for line in text.splitlines():
            if m := _HOLD.search(line):
                out[robot].append({"task": m.group(1), "round": int(m.group(2)), "t": float(m.group(3))})
            elif (m := _ANSWER.search(line)) and out[robot] and "answered_t" not in out[robot][-1]:
                out[robot][-1].update(answered_t=float(m.group(3)), outcome=m.group(4))
    return out


def _holder_at(audit, task: str, robot: str, t: float, *, completed: bool = False) -> bool:
    """Whether the record named ``robot`` the task's holder at ``t``; with ``completed``, its completion by
    that robot counts too (the station records a completion at the report's own simulated time)."""
    state = None
    for e in audit:
        if e["task_id"] == task and e["t"] <= t:
            state = (e["state"], e.get("robot"))
    named = HELD + (("completed",) if completed else ())
    return state is not None and state[0] in named and state[1] == robot


def _committed_at(samples: list[tuple[float, str | None]], t: float) -> str | None:
    """The task a robot last said it was committed to at or before ``t``."""
    before = [task for at, task in sorted(samples, key=lambda s: s[0]) if at <= t]
    return before[-1] if before else None


def _partitioned_hold(run, chaos, reports: list[Report], logs, audit) -> Invariant:
    """Every robot committed to a task when its host was cut off for longer than the lease took no sub-task
    step of it from the lease's end until its owner answered: it logged a hold and an answer with nothing
    done in between, or the owner's status reached it before its first step (then it never worked on the
    task again unless the record named it the holder)."""
    problems, held, answered_first = [], 0, 0
    seen = holds(logs)
    samples = chaos.claims.samples if chaos.claims else {}
    for host, down, up in chaos.outages:
        if up - down <= LEASE_S:
            continue
        for robot in (r for r, h in chaos.placement.items() if h == host):
            task = _committed_at(samples.get(robot, []), down)
            if task is None or not _holder_at(audit, task, robot, down):
                continue
            hold = next((h for h in seen.get(robot, []) if h["task"] == task and h["t"] >= down), None)
            later = [r for r in work(reports) if r.robot == robot and r.task == task and r.t > down + LEASE_S]
            if hold is not None:
                held += 1
                if "answered_t" not in hold:
                    problems.append(f"{robot} held {task} from t={hold['t']:.1f} and its station never answered")
                later = [r for r in later if r.t < hold.get("answered_t", float("inf"))]
                if later:
                    problems.append(f"{robot} advanced {task} while on hold: t={later[0].t:.1f}")
                continue
            answered_first += 1
            stray = [r for r in later if not _holder_at(audit, task, robot, r.t, completed=True)]
            if stray:
                problems.append(f"{robot} advanced {task} at t={stray[0].t:.1f} after the outage ({down:.1f}-"
                                f"{up:.1f}) without a hold, and the record did not name it")  # fmt: skip
    detail = "; ".join(problems) or (
        f"{held} robot(s) held until their station answered, {answered_first} heard their station's answer "
        "before any step" if held + answered_first else "no robot was committed to a task through an outage "
        "longer than the lease"
    )  # fmt: skip
    return Invariant("a partitioned robot stops and holds (lease rule)", not problems, detail)


def episodes(outages: list[tuple[str, float, float]]) -> list[tuple[str, float, float]]:
    """Outages of one host less than a lease apart (a flapping link) as one episode: healed at the last up."""
    out: list[tuple[str, float, float]] = []
    for host, down, up in sorted(outages, key=lambda o: (o[0], o[1])):
        if out and out[-1][0] == host and down - out[-1][2] < LEASE_S:
            out[-1] = (host, out[-1][1], up)
        else:
            out.append((host, down, up))
    return out


def convergence(run, chaos) -> list[dict[str, Any]]:
    """For each outage (a flapping link's outages as one), in simulated seconds after the heal: when every
    robot of the host was heard again (``heard_s``), and when each said what its station's record agrees with
    (``converged_s``; ``after_heard_s`` counts from its first word). None where a robot never was."""
    audit = _audit(chaos)
    samples = chaos.claims.samples if chaos.claims else {}
    out = []
    for host, down, up in episodes(chaos.outages):
        heard: list[float | None] = []
        agreed: list[float | None] = []
        after: list[float | None] = []
        for robot in (r for r, h in chaos.placement.items() if h == host):
            later = [(t, task) for t, task in sorted(samples.get(robot, []), key=lambda s: s[0]) if t >= up]
            first = later[0][0] if later else None
            ok = next((t for t, task in later if _agrees(run, audit, robot, task, t)), None)
            heard.append(first)
            agreed.append(ok)
            after.append(None if ok is None else ok - first)
        out.append({"host": host, "down": round(down, 3), "up": round(up, 3), "heard_s": _worst(heard, up),
                    "converged_s": _worst(agreed, up), "after_heard_s": _worst(after, 0.0)})  # fmt: skip
    return out


def _agrees(run, audit, robot: str, task: str | None, t: float) -> bool:
    mine = {x for x in run.task_ids if _holder_at(audit, x, robot, t)}
    return (task is None and not mine) or (task is not None and task in mine)


def _worst(values: list[float | None], origin: float) -> float | None:
    if not values or any(v is None for v in values):
        return None
    return round(max(values) - origin, 3)


def _converged(run, chaos) -> Invariant:
    figures = convergence(run, chaos)
    late = [f for f in figures if f["after_heard_s"] is None or f["after_heard_s"] > CONVERGE_PROTOCOL_S]
    detail = (
        "; ".join(f"host {f['host']} healed at t={f['up']:g}: " + ("a robot was never heard again or never agreed"
                  if f["after_heard_s"] is None else f"agreed {f['after_heard_s']:g} s after its first word")
                  for f in late)
        or "; ".join(f"host {f['host']} healed at t={f['up']:g}: heard again after {f['heard_s']:g} s, agreed after "
                     f"{f['converged_s']:g} s" for f in figures)
        or "no outage"
    )  # fmt: skip
    return Invariant(f"converged within {CONVERGE_PROTOCOL_S:g} s of being heard again", not late, detail)


def check(run, chaos) -> list[Invariant]:
    """The partition invariants of a finished run on namespace hosts (see the module docstring)."""
    reports = sorted(chaos.reports.reports, key=lambda r: r.t) if chaos.reports else []
    audit = _audit(chaos)
    rounds = announced_rounds(audit)
    logs = robot_logs(run.dir)
    acks = chaos.reports.acks if chaos.reports else set()
    return [
        _exactly_once(run, chaos, reports, logs, audit),
        _no_double_holders(run, chaos, reports, rounds),
        _no_stale_award(audit, rounds, acks, reports),
        _partitioned_hold(run, chaos, reports, logs, audit),
        _converged(run, chaos),
    ]
