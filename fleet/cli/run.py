"""``btfleet run``: run one scenario end to end and write its results (see docs/fleet.md)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from fleet.cli import options


def run(
    scenario: options.ScenarioFile = None,
    robots: Annotated[int | None, typer.Option("--robots", help="Number of robots (NR).")] = None,
    stations: Annotated[int | None, typer.Option("--stations", help="Number of stations.")] = None,
    tasks_per_robot: Annotated[
        int | None, typer.Option("--tasks-per-robot", help="Generated tasks per robot (NT; TNT = NR x NT).")
    ] = None,
    map_: Annotated[str | None, typer.Option("--map", help="Built-in map (paper), ROS .yaml or native .toml.")] = None,
    seed: options.Seed = None,
    lockstep: Annotated[bool, typer.Option("--lockstep", help="Lockstep clock (the default).")] = False,
    speed: Annotated[
        float | None, typer.Option("--speed", help="Free-running clock at X simulated seconds per wall second.")
    ] = None,
    platform: Annotated[
        str | None, typer.Option("--platform", help="world, or ros2: robots drive through ROS 2 topics (free clock).")
    ] = None,
    cid_arch: Annotated[str | None, typer.Option("--cid-arch", help="Robots' CID network: default or paper.")] = None,
    cid_from: Annotated[
        Path | None, typer.Option("--cid-from", help="Results of an earlier run: start each robot from its CID.")
    ] = None,
    results_dir: options.ResultsDir = None,
    sim_time_limit: options.SimTimeLimit = None,
    progress: Annotated[str, typer.Option("--progress", help="auto (rich on a terminal), plain or rich.")] = "auto",
    dashboard: Annotated[bool, typer.Option("--dashboard", help="Start the live web dashboard with the run.")] = False,
    dashboard_port: Annotated[int, typer.Option("--dashboard-port", help="Its port on 127.0.0.1 (0: any).")] = 8080,
) -> None:
    """Run a scenario: router, world, stations and robots as OS processes; results in a directory."""
    from fleet.run import progress as progress_mod
    from fleet.run.runner import Runner
    from fleet.run.scenario import ScenarioError, load, with_overrides

    if lockstep and speed is not None:
        typer.echo("error: choose --lockstep or --speed, not both", err=True)
        raise typer.Exit(2)
    if progress not in ("auto", "plain", "rich"):
        typer.echo(f"error: --progress {progress!r}: use auto, plain or rich", err=True)
        raise typer.Exit(2)
    clock = "lockstep" if lockstep else ("free" if speed is not None or platform == "ros2" else None)
    try:
        sc = with_overrides(
            load(scenario),
            robots=robots,
            stations=stations,
            tasks_per_robot=tasks_per_robot,
            map=map_,
            seed=seed,
            clock=clock,
            speed=speed,
            platform=platform,
            cid_arch=cid_arch,
            cid_from=str(cid_from) if cid_from else None,
            sim_time_limit_s=sim_time_limit,
        )
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    out = results_dir or Path("runs") / f"{sc.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    if out.exists() and any(out.iterdir()):
        typer.echo(f"error: --results {out}: the directory is not empty (results are never mixed)", err=True)
        raise typer.Exit(2)
    view = progress_mod.make(progress)
    runner = Runner(
        sc,
        out.resolve(),
        on_update=view.update,
        on_line=view.line,
        dashboard_port=dashboard_port if dashboard else None,
    )
    try:
        code = runner.run()
    finally:
        view.close()
    table = getattr(runner, "summary_table", None)
    if table:
        typer.echo(table)
        typer.echo(f"results in {out}/ (summary.json, events.jsonl, cid/, logs/)")
    else:
        typer.echo(f"no results (logs in {out}/logs/)", err=True)
    sys.stdout.flush()
    raise typer.Exit(code)
