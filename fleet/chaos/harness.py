"""Chaos runs: ``btfleet run`` with faults from a seeded schedule (``fleet.chaos.plan``, injected by
``fleet.chaos.injector``), and the invariants checked at the end.

``check`` tests the invariants:

- every submitted task is completed, or failed with a reason;
- no task is completed twice (neither on the wire nor in the stations' audit logs);
- no two robots hold the same task at once;
- no task is lost across a station restart;
- no process crashed except those killed on purpose.
"""

from __future__ import annotations

import collections
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleet.chaos.plan import FaultPlan

if TYPE_CHECKING:
    from fleet.chaos.injector import Chaos
    from fleet.run.runner import Runner

#: Two robots may both report a task as theirs for this long (simulated) while it changes hands.
HANDOVER_S = 6.0


@dataclass
class Invariant:
    name: str
    held: bool
    detail: str = ""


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


def check(run: Runner, chaos: Chaos) -> list[Invariant]:
    """The invariants of a finished chaos run: the run's tasks and events, against what chaos recorded."""
    out = []
    ids = list(run.task_ids)
    final = chaos.final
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
    wire = collections.Counter(e["task_id"] for e in run.obs.events if e["kind"] == "completed")
    logged = collections.Counter(
        e["task_id"] for events in chaos.audit.values() for e in events if e.get("state") == "completed"
    )
    twice = sorted({t for t, n in wire.items() if n > 1} | {t for t, n in logged.items() if n > 1})
    out.append(
        Invariant(
            "no task completed twice",
            not twice and bool(chaos.audit),
            f"twice: {', '.join(twice)}" if twice else f"{sum(logged.values())} completions in the audit logs",
        )
    )
    claims = chaos.claims.intervals(chaos.robot_killed_at) if chaos.claims else {}
    doubles = double_holders(claims)
    out.append(
        Invariant(
            "no two robots hold the same task",
            not doubles and bool(claims),
            "; ".join(doubles) or f"{sum(len(v) for v in claims.values())} holding spans of {len(claims)} task(s)",
        )
    )
    lost = [(r["station"], sorted(set(r["before"]) - set(r.get("after", [])))) for r in chaos.restarts]
    lost = [(s, ids_) for s, ids_ in lost if ids_]
    out.append(
        Invariant(
            "no task lost across a station restart",
            not lost,
            "; ".join(f"{s} lost {', '.join(ids_)}" for s, ids_ in lost)
            or (
                f"{sum(len(r['before']) for r in chaos.restarts)} task(s) kept over {len(chaos.restarts)} restart(s)"
                if chaos.restarts
                else "no station restarted"
            ),
        )
    )
    crashed = [c.name for c in run.state.crashes if c.name not in chaos.killed]
    killed = ", ".join(sorted(chaos.killed)) or "none"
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
    from fleet.chaos.injector import Chaos  # late: the runner's imports, so ``btfleet --help`` stays quick
    from fleet.run.runner import Runner

    chaos = Chaos(plan, sc.seed)
    run = Runner(sc, results_dir, on_line=on_line, hooks=chaos, env=plan.env(sc.seed))
    code = run.run()
    invariants = check(run, chaos) if run.layout is not None else [Invariant("run set up", False, run.ended)]
    return result_of(sc, str(plan), run, code, chaos, invariants, results_dir)


def result_of(sc, faults: str, run, code: int, chaos, invariants: list[Invariant], results_dir: Path, **extra) -> dict:
    """The figures of one chaos run, with ``extra`` (what a kind of run knows besides), written to ``chaos.json``."""
    summary = getattr(run, "exit_summary", {}) or {}
    result = {
        "seed": sc.seed,
        "faults": faults,
        "ended": run.ended,
        "exit_code": code,
        "tasks": summary.get("tasks", {}),
        "sim_time_s": summary.get("sim_time_s"),
        "wall_s": summary.get("wall_s"),
        "injected": chaos.injected,
        **extra,
        "invariants": [{"name": i.name, "held": i.held, "detail": i.detail} for i in invariants],
        "held": all(i.held for i in invariants),
        "report": report(invariants),
    }
    results_dir.mkdir(parents=True, exist_ok=True)
    (results_dir / "chaos.json").write_text(json.dumps(result, indent=2) + "\n")
    return result
