"""``btfleet robot``: the robot process's own command line (``robot_agent.options``), handed over unchanged.

The robot parses its options with argparse so that a robot process never imports typer; this command
only forwards its arguments, so ``btfleet robot`` and ``python -m robot_agent`` are one command.
"""

from __future__ import annotations

import typer

CONTEXT = {"allow_extra_args": True, "ignore_unknown_options": True}


def robot(ctx: typer.Context) -> None:
    """Run a robot: its behavior tree, CID bids, task execution, transfers, help calls and recharging."""
    from robot_agent.__main__ import main

    try:
        main(list(ctx.args))
    except SystemExit as exc:
        raise typer.Exit(exc.code or 0) from None
