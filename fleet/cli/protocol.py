"""``btfleet protocol ...``: export the JSON Schemas, check the contract, spy on a fleet."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from fleet.cli import options

app = typer.Typer(help="The message contract between btfleet processes.", no_args_is_help=True)


@app.command("schema")
def schema(
    out: Annotated[Path, typer.Option("--out", help="Directory for <Message>.json files.")] = Path("protocol/schemas"),
) -> None:
    """Write the JSON Schema of every message."""
    from protocol.schema import write_schemas

    paths = write_schemas(out)
    typer.echo(f"wrote {len(paths)} schemas to {out}")


@app.command("check")
def check() -> None:
    """Compare the code's schemas with the committed ones; exit 1 naming each difference."""
    from protocol.schema import contract_differences

    problems = contract_differences()
    for line in problems:
        typer.echo(line, err=True)
    if problems:
        typer.echo("the contract changed: if that is deliberate, run `btfleet protocol schema`", err=True)
        raise typer.Exit(1)
    typer.echo("contract matches protocol/schemas")


@app.command("spy")
def spy(
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
    count: Annotated[int, typer.Option("--count", help="Stop after this many messages (0: never).")] = 0,
) -> None:
    """Print every message of a fleet as one JSON line: key, type and decoded fields."""
    import json

    from protocol.codec import to_jsonable
    from protocol.transport import Envelope, Node

    node = Node(options.transport_settings(connect, listen, mode), fleet, "client", "spy")
    node.subscribe(node.keys.everything())
    seen = 0
    try:
        while count == 0 or seen < count:
            node.inbox.wait(0.5)
            for item in node.inbox.drain():
                if isinstance(item, Envelope):
                    line = {"key": item.key, "type": type(item.msg).__name__, "msg": to_jsonable(item.msg)}
                    sys.stdout.write(json.dumps(line) + "\n")
                    sys.stdout.flush()
                    seen += 1
    except KeyboardInterrupt:
        pass
    finally:
        node.close()
