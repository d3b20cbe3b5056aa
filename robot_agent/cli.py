"""``btfleet robot``: run one robot process (behavior tree, CID, bidder) against the world.

The options are declared here, for typer; the work is ``robot_agent.entry.run_robot``, which the lean
entry point (``robot_agent/__main__.py``) calls too, without importing typer. Heavy imports (numpy, the
planner, the CID) stay inside it so ``btfleet --help`` stays quick; torch is never imported here (only
the CID's training thread does, when it retrains).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from protocol import options


def robot(
    id_: Annotated[str, typer.Option("--id", help="Robot id, e.g. r1.")],
    tree: Annotated[
        Path | None, typer.Option("--tree", help="BehaviorTree.CPP v4 XML (default: the shipped tree).")
    ] = None,
    cid_db: Annotated[
        str | None, typer.Option("--cid-db", help="CID SQLite file (default ./robot-<id>.cid.db).")
    ] = None,
    cid_arch: Annotated[
        str, typer.Option("--cid-arch", help="CID network: default or paper (4-20-20-2 linear).")
    ] = "default",
    capabilities: Annotated[
        str, typer.Option("--capabilities", help="Comma-separated capabilities, e.g. lift,handover.")
    ] = "",
    max_v: Annotated[float, typer.Option("--max-v", help="Top speed, m/s.", min=0.01, max=10)] = 0.5,
    max_w: Annotated[float, typer.Option("--max-w", help="Top turn rate, rad/s.", min=0.01, max=20)] = 1.5,
    radius: Annotated[float, typer.Option("--radius", help="Body radius, m.", min=0.01, max=5)] = 0.25,
    spawn: Annotated[
        str | None, typer.Option("--spawn", help="Where to appear: X,Y[,THETA] (default: the world picks).")
    ] = None,
    battery_pct: Annotated[
        float | None, typer.Option("--battery-pct", help="Initial charge, % (scenarios).", min=0, max=100)
    ] = None,
    battery_wh: Annotated[
        float | None, typer.Option("--battery-wh", help="Battery capacity, Wh (scenarios).", min=0.001)
    ] = None,
    battery_health: Annotated[
        float | None, typer.Option("--battery-health", help="Usable share of the capacity.", min=0.01, max=1)
    ] = None,
    retrain_min_rows: Annotated[
        int, typer.Option("--retrain-min-rows", help="Fewest CID rows worth a retraining.", min=1)
    ] = 20,
    retrain_epochs: Annotated[int, typer.Option("--retrain-epochs", help="Most epochs per retraining.", min=1)] = 100,
    check_period: Annotated[
        float, typer.Option("--check-period", help="CanContinue/CanReturn refresh, sim s.", min=0)
    ] = 1.0,
    queue_depth: Annotated[
        int, typer.Option("--queue-depth", help="Tasks to queue after the one under way (0 or 1).", min=0, max=1)
    ] = 1,
    stuck_s: Annotated[
        float, typer.Option("--stuck-after", help="No 0.5 m of progress for this long: call help.", min=1)
    ] = 30.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the robot's random choices (CID training).")] = 0,
    field_cache: Annotated[
        str | None,
        typer.Option(
            "--field-cache",
            envvar="BTFLEET_FIELD_CACHE",
            help="Directory the robots of a run share planning distance fields through (btfleet run sets one).",
        ),
    ] = None,
    lease_ms: Annotated[int | None, typer.Option("--lease-ms", help="Zenoh transport lease (ms).")] = None,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
) -> None:
    """Run a robot: its behavior tree, CID bids, task execution, transfers, help calls and recharging."""  # fmt: skip
    given = dict(locals())
    from .entry import run_robot

    try:
        run_robot(**given)
    except SystemExit as exc:  # a bad option (already reported)
        raise typer.Exit(exc.code) from None
