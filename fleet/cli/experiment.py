"""`btfleet experiment paper`: the typer command over ``fleet.experiments.paper``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer


def _ints(text: str, what: str) -> list[int]:
    try:
        vals = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise typer.BadParameter(f"{what}: expected comma-separated integers, got {text!r}") from None
    if not vals or min(vals) < 1:
        raise typer.BadParameter(f"{what}: expected positive integers, got {text!r}")
    return vals


def paper_map():
    """The dissertation's map as the occupancy grid the robots plan on."""
    from world_server.grid import to_occupancy_grid
    from world_server.maps import load_map

    return to_occupancy_grid(load_map("paper"))


def make_app() -> typer.Typer:
    app = typer.Typer(help="Experiments: reproduce the dissertation's chapter 4 and compare with optimal plans.")

    @app.command("paper")
    def paper(
        out: Annotated[Path, typer.Option("--out", help="Output directory (must be empty or new).")],
        robots: Annotated[str, typer.Option("--robots", help="NR values, comma-separated.")] = "1,2,3,4,5",
        tasks_per_robot: Annotated[str, typer.Option("--tasks-per-robot", help="NT values.")] = "1,2,3,4,5",
        repeats: Annotated[int, typer.Option("--repeats", help="Training repeats per curve.")] = 5,
        seed: Annotated[int, typer.Option("--seed", help="Random seed of the layouts, trainings and runs.")] = 1,
        jobs: Annotated[int, typer.Option("--jobs", help="`btfleet run`s at once.")] = 3,
        quick: Annotated[bool, typer.Option("--quick", help="2x2 grid, 2 repeats, short caps.")] = False,
        resume: Annotated[bool, typer.Option("--resume", help="Reuse finished runs already under --out.")] = False,
    ) -> None:
        """Training curves, the NR x NT grid before/after retraining, and allocation quality; writes report.md."""
        from rich.console import Console

        from fleet.experiments.paper import Config, run

        if out.exists() and any(out.iterdir()) and not resume:
            typer.echo(f"error: --out {out} is not empty", err=True)
            raise typer.Exit(2)
        if repeats < 1:
            raise typer.BadParameter("--repeats must be >= 1")
        if quick:
            cfg = Config.quick(out, seed)
        else:
            cfg = Config(
                out, _ints(robots, "--robots"), _ints(tasks_per_robot, "--tasks-per-robot"), repeats, seed, jobs
            )
        cfg.resume = resume
        cfg.command = "btfleet " + " ".join(sys.argv[1:])
        head = run(cfg, paper_map, Console(stderr=True))
        typer.echo(f"report: {out / 'report.md'}")
        typer.echo(f"mean abs errors: {head['mae']}")
        typer.echo(f"ratios to optimal: {head['ratios']}")

    return app
