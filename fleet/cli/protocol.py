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
    count: Annotated[int, typer.Option("--count", help="Stop after this many printed messages (0: never).")] = 0,
    topic: Annotated[
        list[str] | None,
        typer.Option(
            "--topic",
            help="Print only keys matching this (repeatable): a topic name (bid, state) or a key expression "
            "under btfleet/<fleet>/ such as 'robot/r1/**' or '*/*/award/*'.",
        ),
    ] = None,
    exclude: Annotated[
        list[str] | None,
        typer.Option("--exclude", help="Leave out keys matching this (repeatable; same patterns as --topic)."),
    ] = None,
    type_: Annotated[
        list[str] | None,
        typer.Option("--type", help="Print only messages of this type (repeatable), e.g. Bid, Award, TaskStatus."),
    ] = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
) -> None:
    """Print the messages of a fleet as JSON lines (key, type, decoded fields), filtered by key and type."""
    import json

    from protocol.codec import to_jsonable
    from protocol.messages import MESSAGES
    from protocol.transport import Envelope, Node, TransportError

    options.start_logging("spy", log_level, log_json)
    known = {m.__name__ for m in MESSAGES}
    unknown = sorted(set(type_ or []) - known)
    if unknown:
        typer.echo(f"error: --type: unknown message type {', '.join(unknown)} (known: {', '.join(sorted(known))})",
                   err=True)  # fmt: skip
        raise typer.Exit(2)
    try:
        keep = KeyFilter(fleet, topic or [], exclude or [])
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    try:
        node = Node(options.transport_settings(connect, listen, mode), fleet, "client", "spy")
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(exc.exit_code) from None
    node.subscribe(node.keys.everything())
    types = set(type_ or [])
    seen = 0
    try:
        while count == 0 or seen < count:
            node.inbox.wait(0.5)
            for item in node.inbox.drain():
                if not isinstance(item, Envelope) or (types and type(item.msg).__name__ not in types):
                    continue
                if not keep(item.key):
                    continue
                line = {"key": item.key, "type": type(item.msg).__name__, "msg": to_jsonable(item.msg)}
                sys.stdout.write(json.dumps(line) + "\n")
                sys.stdout.flush()
                seen += 1
                if count and seen >= count:
                    break
    except KeyboardInterrupt:
        pass
    finally:
        node.close()


class KeyFilter:
    """Which keys ``spy`` prints: any ``--topic`` pattern matches (or none was given) and no ``--exclude`` does.

    A pattern without ``/`` is a topic name (``bid`` matches ``*/*/bid`` and ``*/*/bid/*``); any other is a
    Zenoh key expression under ``btfleet/<fleet>/`` (``robot/r1/**``), or a whole key from ``btfleet/``.
    """

    def __init__(self, fleet: str, topics: list[str], excludes: list[str]) -> None:
        self.namespace = f"btfleet/{fleet}"
        self.topics = [e for p in topics for e in self._exprs(p, "--topic")]
        self.excludes = [e for p in excludes for e in self._exprs(p, "--exclude")]

    def _exprs(self, pattern: str, option: str) -> list:
        import zenoh

        from protocol.transport import zenoh_reason

        text = pattern.strip().strip("/")
        if not text:
            raise ValueError(f"{option}: empty pattern")
        if "/" not in text and text not in ("*", "**"):
            forms = [f"{self.namespace}/*/*/{text}", f"{self.namespace}/*/*/{text}/*"]
        else:
            forms = [text if text.startswith("btfleet/") else f"{self.namespace}/{text}"]
        try:
            return [zenoh.KeyExpr(f) for f in forms]
        except Exception as exc:  # zenoh raises ZError on a malformed key expression
            raise ValueError(f"{option}: {pattern!r} is not a key pattern: {zenoh_reason(exc)}") from None

    def __call__(self, key: str) -> bool:
        import zenoh

        k = zenoh.KeyExpr(key)
        if self.topics and not any(e.includes(k) for e in self.topics):
            return False
        return not any(e.includes(k) for e in self.excludes)
