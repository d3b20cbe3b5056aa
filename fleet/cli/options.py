"""Command-line options every fleet process and client shares, in one place.

``--fleet``, ``--connect`` (repeatable), ``--listen``, ``--mode``, ``--log-level``
and ``--log-json``; each falls back to its ``BTFLEET_*`` environment variable.
"""

from __future__ import annotations

from typing import Annotated

import typer

from protocol.transport import TransportSettings

Fleet = Annotated[
    str, typer.Option("--fleet", envvar="BTFLEET_FLEET", help="Fleet namespace: keys live under btfleet/<fleet>/.")
]
Connect = Annotated[
    list[str] | None,
    typer.Option("--connect", help="Zenoh endpoint to connect to (repeatable); default tcp/127.0.0.1:7447."),
]
Listen = Annotated[list[str] | None, typer.Option("--listen", help="Zenoh endpoint to listen on (repeatable).")]
Mode = Annotated[str | None, typer.Option("--mode", help="Zenoh mode: client (default), peer or router.")]
LogLevel = Annotated[
    str, typer.Option("--log-level", envvar="BTFLEET_LOG_LEVEL", help="DEBUG, INFO, WARNING or ERROR.")
]
LogJson = Annotated[bool, typer.Option("--log-json", help="Log one JSON object per line.")]


def transport_settings(
    connect: list[str] | None, listen: list[str] | None, mode: str | None, lease_ms: int | None = None
) -> TransportSettings:
    """Settings from the environment, overridden by whatever was given on the command line."""
    return TransportSettings.from_env(connect=connect, listen=listen, mode=mode, lease_ms=lease_ms)
