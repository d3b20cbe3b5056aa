"""``btfleet dashboard``: the live web dashboard of a fleet, with the BT studio.

``command(mounts)`` builds the typer command; the top-level ``cli.py`` passes the studio's API (which
lives with the BT tools in ``robot_agent.bt.studio``) so this package never imports the robot.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any

import typer

from protocol import options

Host = Annotated[str, typer.Option("--host", help="Address to bind (default 127.0.0.1; others need --allow-remote).")]
Port = Annotated[int, typer.Option("--port", min=0, max=65535, help="TCP port (0: any free port).")]
Token = Annotated[
    str | None,
    typer.Option("--token", envvar="BTFLEET_DASHBOARD_TOKEN", help="Access token (required with --allow-remote)."),
]
AllowRemote = Annotated[
    bool, typer.Option("--allow-remote", help="Allow binding to an address other than loopback (needs --token).")
]
Rate = Annotated[float, typer.Option("--rate", help="Frames per second pushed to each browser (0.5-60).")]


def command(mounts: dict[str, Callable[[], Any]] | None = None):
    """The ``dashboard`` command; ``mounts`` maps URL prefixes to factories of extra ASGI apps."""

    def dashboard(
        fleet: options.Fleet = "default",
        connect: options.Connect = None,
        listen: options.Listen = None,
        mode: options.Mode = None,
        host: Host = "127.0.0.1",
        port: Port = 8080,
        token: Token = None,
        allow_remote: AllowRemote = False,
        rate: Rate = 15.0,
        log_level: options.LogLevel = "INFO",
        log_json: options.LogJson = False,
    ) -> None:
        """Serve the fleet's live dashboard and the BT studio in the browser (read-only: it never commands)."""
        from protocol.logs import setup_logging
        from protocol.transport import TransportError

        from .server import DashboardError, serve

        setup_logging("dashboard", log_level, log_json)
        if not 0.5 <= rate <= 60:
            raise typer.BadParameter(f"{rate} is not in 0.5..60", param_hint="--rate")
        try:
            settings = options.transport_settings(connect, listen, mode)
            apps = {path: factory() for path, factory in (mounts or {}).items()}
            serve(
                settings,
                fleet,
                host=host,
                port=port,
                token=token,
                allow_remote=allow_remote,
                rate=rate,
                mounts=apps,
            )
        except (DashboardError, TransportError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None

    return dashboard
