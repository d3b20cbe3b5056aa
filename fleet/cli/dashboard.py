"""``btfleet dashboard``: the live web dashboard of a fleet, with the BT studio.

The BT studio's API (``fleet.dashboard.studio``) is mounted at ``/studio/api``. The web stack is the
optional ``btfleet[dashboard]`` extra; without it the command says how to install it.
"""

from __future__ import annotations

from typing import Annotated

import typer

from fleet.cli import options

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


WEB_STACK = ("starlette", "uvicorn", "websockets")


def missing_web_stack() -> str | None:
    """A one-line error when the dashboard extra is not installed, else None."""
    import importlib.util

    missing = [m for m in WEB_STACK if importlib.util.find_spec(m) is None]
    if not missing:
        return None
    return f"the dashboard needs {', '.join(missing)}: pip install 'btfleet[dashboard]'"


def dashboard(
    fleet: options.Fleet = "default",
    lease_ms: options.LeaseMs = None,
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
    problem = missing_web_stack()
    if problem:
        typer.echo(f"error: {problem}", err=True)
        raise typer.Exit(2)
    from fleet.dashboard.server import DashboardError, serve
    from fleet.dashboard.studio.app import make_app as studio_api
    from protocol.transport import TransportError

    options.start_logging("dashboard", log_level, log_json)
    if not 0.5 <= rate <= 60:
        raise typer.BadParameter(f"{rate} is not in 0.5..60", param_hint="--rate")
    try:
        settings = options.transport_settings(connect, listen, mode, lease_ms)
        apps = {"/studio/api": studio_api()}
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
    except DashboardError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(exc.exit_code) from None
