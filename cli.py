"""The ``btfleet`` command: wires the packages' commands into one typer app.

Each package keeps its own commands; this module only assembles them, so a
robot, a station and the world never import each other.
"""

from __future__ import annotations

from typing import Annotated

import typer

from protocol import options
from protocol.cli import app as protocol_app
from robot_agent import cli as robot_cli
from robot_agent.bt.cli import app as bt_app
from world_server import cli as world_cli

app = typer.Typer(
    name="btfleet",
    help="Decentralized multi-robot task allocation with behavior trees, auctions and learned bids.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
app.add_typer(protocol_app, name="protocol")
app.add_typer(bt_app, name="bt")
app.command("world")(world_cli.world)
app.command("robot")(robot_cli.robot)


@app.command("router")
def router(
    listen: options.Listen = None,
    connect: options.Connect = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
) -> None:
    """Run a Zenoh router (listens on tcp/127.0.0.1:7447 unless told otherwise)."""
    from protocol.logs import setup_logging
    from protocol.router import run_router

    setup_logging("router", log_level, log_json)
    run_router(listen or [], connect or [])


@app.command("version")
def version(
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Print btfleet's version and protocol schema version."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    from protocol import SCHEMA_MAJOR, SCHEMA_MINOR

    try:
        ver = dist_version("btfleet")
    except PackageNotFoundError:
        ver = "unknown (not installed)"
    text = f'{{"btfleet": "{ver}", "protocol": "{SCHEMA_MAJOR}.{SCHEMA_MINOR}"}}'
    typer.echo(text if json_out else f"btfleet {ver}, protocol {SCHEMA_MAJOR}.{SCHEMA_MINOR}")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
