"""``btfleet version``: btfleet's version and its protocol schema version."""

from __future__ import annotations

from typing import Annotated

import typer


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
