"""The ``btfleet`` command: wires the packages' commands into one typer app.

Each package keeps its own commands; this module only assembles them, so a
robot, a station and the world never import each other.
"""

from __future__ import annotations

from typing import Annotated

import typer

from protocol import options
from protocol.cli import app as protocol_app
from protocol.dashboard import cli as dashboard_cli
from protocol.launch import chaos_cli, run_cli
from protocol.launch import cli as launch_cli
from robot_agent import cli as robot_cli
from robot_agent.bt.cli import app as bt_app
from robot_agent.cid.cli import app as cid_app
from robot_agent.experiments import cli as experiment_cli
from station import cli as station_cli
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
launch_cli.register(app)  # up, ps, logs, down
app.command("run")(run_cli.run)
app.add_typer(cid_app, name="cid")
app.command("station")(station_cli.station)
app.add_typer(station_cli.tasks_app, name="tasks")
app.add_typer(station_cli.help_app, name="help")
app.command("chaos")(chaos_cli.chaos)
app.command("robot")(robot_cli.robot)


def _paper_map():
    from world_server.grid import to_occupancy_grid
    from world_server.maps import load_map

    return to_occupancy_grid(load_map("paper"))


app.add_typer(experiment_cli.make_app(_paper_map), name="experiment")


def _studio_api():
    from robot_agent.bt.studio.app import make_app

    return make_app()


app.command("dashboard")(dashboard_cli.command(mounts={"/studio/api": _studio_api}))


@app.command("router")
def router(
    listen: options.Listen = None,
    connect: options.Connect = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
    config: Annotated[
        str | None, typer.Option("--config", help="Zenoh JSON5 configuration (TLS, access control): see deploy/.")
    ] = None,
) -> None:
    """Run a Zenoh router (listens on tcp/127.0.0.1:7447 unless told otherwise)."""
    from protocol.logs import setup_logging
    from protocol.router import run_router
    from protocol.transport import TransportError

    setup_logging("router", log_level, log_json)
    try:
        run_router(listen or [], connect or [], config_file=config)
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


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
