"""Command-line options the fleet's commands share, in one place.

``--fleet``, ``--connect`` (repeatable), ``--listen``, ``--mode``, ``--log-level`` and ``--log-json``
(each falls back to its ``BTFLEET_*`` environment variable) for every process and client, and
``start_logging``, which applies the last two; the scenario options of ``btfleet run`` and ``btfleet
chaos``; and ``client_command``, which gives a client command ``--timeout`` and the fleet options as one
``Client``.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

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
LeaseMs = Annotated[
    int | None,
    typer.Option("--lease-ms", help="Zenoh transport lease (ms): how long a hung peer looks alive (BTFLEET_LEASE_MS)."),
]


def start_logging(process: str, level: str, json_lines: bool) -> None:
    """``--log-level`` and ``--log-json`` applied; an unknown level is a usage error naming the option."""
    from protocol.logs import setup_logging

    try:
        setup_logging(process, level, json_lines)
    except ValueError as exc:
        raise typer.BadParameter(str(exc), param_hint="--log-level") from None


def transport_settings(
    connect: list[str] | None, listen: list[str] | None, mode: str | None, lease_ms: int | None = None
) -> TransportSettings:
    """Settings from the environment, overridden by whatever was given on the command line."""
    return TransportSettings.from_env(connect=connect, listen=listen, mode=mode, lease_ms=lease_ms)


# The options of a scenario run (``btfleet run``, ``btfleet chaos``) ------------------------------------
ScenarioFile = Annotated[
    Path | None, typer.Argument(help="Scenario TOML; without it the embedded default (paper, 3 robots).")
]
Seed = Annotated[
    int | None, typer.Option("--seed", help="Random seed of every random choice (default: the scenario's).")
]
ResultsDir = Annotated[
    Path | None,
    typer.Option("--results", help="Results directory, empty or new (default: one under runs/ named by the time)."),
]
SimTimeLimit = Annotated[
    float | None, typer.Option("--sim-time-limit", help="Stop a run after this many simulated seconds.")
]


# Client commands (``btfleet tasks ...``, ``btfleet help ...``) ---------------------------------------
Timeout = Annotated[float, typer.Option("--timeout", help="Seconds to wait for stations to answer.")]


@dataclass(frozen=True)
class Client:
    """Where a client command finds its fleet, and how long it waits for answers."""

    fleet: str
    connect: list[str] | None
    listen: list[str] | None
    mode: str | None
    timeout: float

    def settings(self) -> TransportSettings:
        return transport_settings(self.connect, self.listen, self.mode)


_CLIENT = ("fleet", "connect", "listen", "mode", "timeout")
#: A client prints its answers on stdout: its log shows only warnings unless asked for more.
ClientLogLevel = Annotated[
    str, typer.Option("--log-level", envvar="BTFLEET_LOG_LEVEL", help="DEBUG, INFO, WARNING (default) or ERROR.")
]


def client_command(timeout: float) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """A command that takes ``client: Client`` gets ``--timeout`` (default ``timeout`` seconds), ``--fleet``,
    ``--connect``, ``--listen``, ``--mode``, ``--log-level`` and ``--log-json`` as options, after its own, and
    receives the first five as one ``Client`` (its logging is set up before it runs)."""

    def wrap(fn: Callable[..., Any]) -> Callable[..., Any]:
        own = [p for p in inspect.signature(fn, eval_str=True).parameters.values() if p.name != "client"]
        kw = inspect.Parameter.KEYWORD_ONLY
        shared = [
            inspect.Parameter("timeout", kw, default=timeout, annotation=Timeout),
            inspect.Parameter("fleet", kw, default="default", annotation=Fleet),
            inspect.Parameter("connect", kw, default=None, annotation=Connect),
            inspect.Parameter("listen", kw, default=None, annotation=Listen),
            inspect.Parameter("mode", kw, default=None, annotation=Mode),
            inspect.Parameter("log_level", kw, default="WARNING", annotation=ClientLogLevel),
            inspect.Parameter("log_json", kw, default=False, annotation=LogJson),
        ]

        @functools.wraps(fn)
        def command(**values: Any) -> Any:
            start_logging("client", values.pop("log_level"), values.pop("log_json"))
            client = Client(**{name: values.pop(name) for name in _CLIENT})
            return fn(client=client, **values)

        params = [p.replace(kind=kw) for p in own] + shared
        command.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
        command.__annotations__ = {p.name: p.annotation for p in params}
        return command

    return wrap
