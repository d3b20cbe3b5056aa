"""The ``btfleet`` command: wires the commands of ``fleet.cli`` into one typer app, and nothing else."""

from __future__ import annotations

import typer

from fleet.cli import chaos as chaos_cli
from fleet.cli import dashboard as dashboard_cli
from fleet.cli import experiment as experiment_cli
from fleet.cli import launch as launch_cli
from fleet.cli import robot as robot_cli
from fleet.cli import router as router_cli
from fleet.cli import run as run_cli
from fleet.cli import station as station_cli
from fleet.cli import tasks as tasks_cli
from fleet.cli import version as version_cli
from fleet.cli import world as world_cli
from fleet.cli.bt import app as bt_app
from fleet.cli.cid import app as cid_app
from fleet.cli.deploy import app as deploy_app
from fleet.cli.map import app as map_app
from fleet.cli.protocol import app as protocol_app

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
app.add_typer(map_app, name="map")
app.command("station")(station_cli.station)
app.add_typer(tasks_cli.tasks_app, name="tasks")
app.add_typer(tasks_cli.help_app, name="help")
app.command("chaos")(chaos_cli.chaos)
app.command("robot", context_settings=robot_cli.CONTEXT, add_help_option=False)(robot_cli.robot)
app.add_typer(experiment_cli.make_app(), name="experiment")
app.command("dashboard")(dashboard_cli.dashboard)
app.command("router")(router_cli.router)
app.command("version")(version_cli.version)
app.add_typer(deploy_app, name="deploy")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
