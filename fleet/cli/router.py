"""``btfleet router``: a Zenoh router for a fleet (``protocol.router``)."""

from __future__ import annotations

from typing import Annotated

import typer

from fleet.cli import options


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
    from protocol.router import run_router
    from protocol.transport import TransportError

    options.start_logging("router", log_level, log_json)
    try:
        run_router(listen or [], connect or [], config_file=config)
    except TransportError as exc:  # an endpoint in use or malformed, a bad config: restarting would not help
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(exc.exit_code) from None
