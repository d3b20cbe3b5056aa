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
    profile: Annotated[
        str | None, typer.Option("--profile", help="default, or seed: chapter 3 as written (docs/profiles.md).")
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
    dashboard_linger: Annotated[
        float | None,
        typer.Option(
            "--dashboard-linger", help="Seconds it serves the final state after the run (default: till Ctrl-C)."
        ),
    ] = None,
) -> None:
    """Run a scenario: router, world, stations and robots as OS processes; results in a directory."""
    from fleet.run import preflight
    from fleet.run import progress as progress_mod
    from fleet.run.runner import Runner
    from fleet.run.scenario import ScenarioError, load, with_overrides

    if lockstep and speed is not None:
        typer.echo("error: choose --lockstep or --speed, not both", err=True)
        raise typer.Exit(2)
    if progress not in ("auto", "plain", "rich"):
        typer.echo(f"error: --progress {progress!r}: use auto, plain or rich", err=True)
        raise typer.Exit(2)
    _check_dashboard(dashboard, dashboard_linger)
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
            profile=profile,
            cid_arch=cid_arch,
            cid_from=str(cid_from) if cid_from else None,
            sim_time_limit_s=sim_time_limit,
        )
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    out = results_dir or Path("runs") / f"{sc.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    try:  # the map, the layout, the ports, the results directory: before anything starts
        port = dashboard_port if dashboard else None
        notes = preflight.check(sc, out, dashboard_port=port, map_from="--map" if map_ else f"{sc.source}: map")
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    for note in notes:
        typer.echo(note)
    view = progress_mod.make(progress)
    runner = Runner(
        sc,
        out.resolve(),
        on_update=view.update,
        on_line=view.line,
        dashboard_port=dashboard_port if dashboard else None,
        keep_dashboard=dashboard_linger != 0,
    )
    try:
        code = runner.run()
    finally:
        view.close()
    table = getattr(runner, "summary_table", None)
    if table:
        typer.echo(table)
        typer.echo(f"results in {out}/ (summary.json, events.jsonl, cid/, logs/)")
    if runner.error:  # the cause last
        typer.echo(f"error: {runner.error} (logs in {out}/logs/)", err=True)
    elif not table:
        typer.echo(f"no results (logs in {out}/logs/)", err=True)
    sys.stdout.flush()
    if runner.lingering:
        until = "until Ctrl-C" if dashboard_linger is None else f"for {dashboard_linger:g} s"
        typer.echo(f"dashboard: serving the final state at {runner.dashboard_url} {until}")
        runner.linger(dashboard_linger)
    raise typer.Exit(code)


def _check_dashboard(dashboard: bool, linger: float | None) -> None:
    """``--dashboard-linger`` belongs to ``--dashboard``; the web stack must be there before anything starts."""
    import math

    from fleet.cli.dashboard import missing_web_stack

    if linger is not None and not dashboard:
        typer.echo("error: --dashboard-linger: only with --dashboard", err=True)
        raise typer.Exit(2)
    if linger is not None and not (math.isfinite(linger) and 0 <= linger <= 86400):
        typer.echo(f"error: --dashboard-linger {linger:g}: not in 0..86400 seconds", err=True)
        raise typer.Exit(2)
    problem = missing_web_stack() if dashboard else None
    if problem:
        typer.echo(f"error: --dashboard: {problem}", err=True)
        raise typer.Exit(2)
