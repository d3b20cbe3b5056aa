"""``btfleet chaos``: run a scenario with injected faults and check the invariants (see fleet/chaos/harness.py).

One run by default. ``--soak MINUTES`` runs again and again, with seeds S, S+1, ..., for that many
minutes of wall time, and sums the figures. The last line printed is JSON. ``--hosts 2|3`` (root) spreads
the fleet over network-namespace hosts and allows link faults (fleet/chaos/hosts.py).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated, NoReturn

import typer


def chaos(
    scenario: Annotated[
        Path | None, typer.Argument(help="Scenario TOML (as for `btfleet run`); without it the embedded default.")
    ] = None,
    faults: Annotated[
        str,
        typer.Option(
            "--faults",
            help="Fault spec, e.g. 'loss=0.2; kill-robot@30; hang-robot@20:5; kill-station@40:1' "
            "(docs/reliability.md).",
        ),
    ] = "none",
    seed: Annotated[int | None, typer.Option("--seed", help="Seed of the scenario and of the fault schedule.")] = None,
    results_dir: Annotated[
        Path | None, typer.Option("--results", help="Results directory (default runs/chaos-<time>).")
    ] = None,
    soak: Annotated[
        float, typer.Option("--soak", help="Keep running (seed, seed+1, ...) for this many wall minutes.")
    ] = 0.0,
    sim_time_limit: Annotated[
        float | None, typer.Option("--sim-time-limit", help="Stop each run after this many simulated seconds.")
    ] = None,
    hosts: Annotated[
        int,
        typer.Option(
            "--hosts",
            help="Spread the fleet over 2 or 3 network-namespace hosts (root): world and "
            "stations on A, robots on B (and C); allows link faults (partition:b@T:S, flap:b@T:S, "
            "link-loss:b=0.3, link-delay:b=200~50).",
        ),
    ] = 0,
    tls: Annotated[bool, typer.Option("--tls", help="With --hosts: routers connect over mutual TLS with ACL.")] = False,
    speed: Annotated[
        float | None, typer.Option("--speed", help="Run the world's clock free at this many simulated s per wall s.")
    ] = None,
) -> None:
    """Run a fleet with faults from a seeded schedule; print whether every invariant held."""
    plan, base, out = _checked(scenario, faults, seed, results_dir, soak, sim_time_limit, hosts, tls, speed)

    def say(text: str) -> None:
        typer.echo(text)

    say(f"chaos: {base.name}, seed {base.seed}, faults: {faults if hosts else plan}")
    runs = _runs(base, out, faults, plan, soak, hosts, tls, say)
    figures = _figures(runs, plan, soak)
    if soak:
        (out / "soak.json").write_text(json.dumps(figures, indent=2) + "\n")
        say(
            f"soak: {figures['runs']} run(s), {figures['tasks_completed']}/{figures['tasks']} tasks completed, "
            f"{figures['faults_injected']} fault(s) injected, every invariant held in "
            f"{figures['runs_all_held']}/{figures['runs']} run(s)"
        )
    say(json.dumps(figures))
    sys.stdout.flush()
    raise typer.Exit(0 if all(r["held"] for r in runs) else 1)


def _fail(text: str) -> NoReturn:
    typer.echo(f"error: {text}", err=True)
    raise typer.Exit(2)


def _checked(scenario, faults, seed, results_dir, soak, sim_time_limit, hosts, tls, speed):
    """The fault plan, the scenario and the results directory, every option checked before anything starts."""
    from fleet.chaos.plan import FaultSpecError, parse_spec
    from fleet.run.scenario import ScenarioError, load, with_overrides

    if hosts not in (0, 2, 3) or (tls and not hosts):
        _fail(f"--hosts {hosts}{' --tls' if tls else ''}: give --hosts 2 or 3 (--tls needs it)")
    clock = {"clock": "free", "speed": speed} if speed is not None else {}
    try:
        if hosts:
            from fleet.chaos.hosts import split_spec

            plan = split_spec(faults, hosts)[1]
        else:
            plan = parse_spec(faults)
        base = with_overrides(load(scenario), seed=seed, sim_time_limit_s=sim_time_limit, **clock)
    except (FaultSpecError, ScenarioError) as exc:
        _fail(str(exc))
    if hosts:
        from fleet.chaos.netns import NetnsError, require

        try:
            require(nft="link-loss" in faults)
        except NetnsError as exc:
            _fail(f"--hosts: {exc}")
    if not 0 <= soak <= 24 * 60:
        _fail(f"--soak {soak:g}: give 0..1440 minutes")
    out = (results_dir or Path("runs") / f"chaos-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    if out.exists() and any(out.iterdir()):
        _fail(f"--results {out}: the directory is not empty")
    return plan, base, out


def _runs(base, out: Path, faults: str, plan, soak: float, hosts: int, tls: bool, say) -> list[dict]:
    """One run, or with ``soak`` runs of seeds S, S+1, ... until that many wall minutes have passed."""
    from fleet.chaos.harness import run_once
    from fleet.run.scenario import with_overrides

    deadline = time.monotonic() + soak * 60
    runs = []
    while True:
        sc = with_overrides(base, seed=base.seed + len(runs))
        where = out / f"seed-{sc.seed}" if soak else out
        if hosts:
            from fleet.chaos.hosts import HostsPlan, run_hosts

            result = run_hosts(sc, where, faults, HostsPlan(hosts, tls), on_line=say)
        else:
            result = run_once(sc, where, plan, on_line=say)
        runs.append(result)
        say(result["report"])
        if not soak or time.monotonic() >= deadline:
            return runs


def _figures(runs: list[dict], plan, soak: float) -> dict:
    injected: dict[str, int] = {}
    for r in runs:
        for f in r["injected"]:
            injected[f["fault"]] = injected.get(f["fault"], 0) + 1
    broken: dict[str, int] = {}
    for r in runs:
        for i in r["invariants"]:
            if not i["held"]:
                broken[i["name"]] = broken.get(i["name"], 0) + 1
    return {
        "faults": runs[0]["faults"] if runs else str(plan),
        "soak_minutes": soak,
        "runs": len(runs),
        "seeds": [r["seed"] for r in runs],
        "tasks": sum(r["tasks"].get("total", 0) for r in runs),
        "tasks_completed": sum(r["tasks"].get("completed", 0) for r in runs),
        "tasks_failed": sum(r["tasks"].get("failed", 0) for r in runs),
        "sim_time_s": round(sum(r["sim_time_s"] or 0 for r in runs), 1),
        "wall_s": round(sum(r["wall_s"] or 0 for r in runs), 1),
        "faults_injected": sum(n for kind, n in injected.items() if kind not in ("resumed", "restarted")),
        "injected_by_kind": injected,
        "runs_all_held": sum(1 for r in runs if r["held"]),
        "broken": broken,
    }
