"""``btfleet bt ...``: validate, render, simulate and convert BehaviorTree.CPP tree files (version 4; version 3
files load with a warning, and ``convert`` writes them as version 4)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Behavior trees: validate, render and simulate BehaviorTree.CPP v4 files.", no_args_is_help=True)


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(1)


def _load(path: Path):
    """The file as a ``Document`` (problems kept in it); its warnings go to stderr."""
    from robot_agent.bt.xml_io import load

    doc = load(path, strict=False)
    for warning in doc.warnings:
        typer.echo(f"warning: {warning}", err=True)
    return doc


@app.command("validate")
def validate(files: Annotated[list[Path], typer.Argument(help="Tree files to check.")]) -> None:
    """Check tree files; exit 0, or 1 listing every error as FILE:LINE: message."""
    from robot_agent.bt.xml_io import check

    bad = 0
    for path in files:
        problems = check(_load(path))
        for problem in problems:
            typer.echo(str(problem), err=True)
        if problems:
            bad += 1
        else:
            typer.echo(f"{path}: ok")
    if bad:
        raise typer.Exit(1)


def _tree_for_drawing(path: Path):
    from robot_agent.bt.builder import build, stub_leaves
    from robot_agent.bt.errors import TreeFileError

    try:
        return build(_load(path), leaf_factory=stub_leaves)
    except TreeFileError as exc:
        for problem in exc.problems:
            typer.echo(str(problem), err=True)
        raise typer.Exit(1) from None


def _read_snapshot(path: Path, tree) -> dict[int, int]:
    """A status snapshot: a ``simulate --json`` line (``{"nodes": {name: status}}``) or ``{id: status}``."""
    from robot_agent.bt.status import parse_status

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise _fail(f"{path}: not a JSON status snapshot: {exc}") from None
    nodes = data.get("nodes", data) if isinstance(data, dict) else None
    if not isinstance(nodes, dict):
        raise _fail(f'{path}: expected an object {{"nodes": {{name: status}}}}')
    out: dict[int, int] = {}
    for key, value in nodes.items():
        matches = [tree.nodes[int(key)]] if str(key).isdigit() and int(key) < len(tree) else tree.find(str(key))
        if not matches:
            raise _fail(f"{path}: no node named {key!r} in the tree")
        try:
            status = parse_status(value)
        except ValueError as exc:
            raise _fail(f"{path}: {key}: {exc}") from None
        for node in matches:
            out[node.id] = status
    return out


@app.command("render")
def render_cmd(
    file: Annotated[Path, typer.Argument(help="Tree file.")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output: .svg, .tex (TikZ), .dot or .txt.")],
    status: Annotated[Path | None, typer.Option("--status", help="JSON status snapshot to colour the tree.")] = None,
) -> None:
    """Draw a tree with a tidy layout and the seed's symbols (and colours, given a status snapshot)."""
    from robot_agent.bt.render import RENDERERS, render

    fmt = out.suffix.lower().lstrip(".")
    if fmt not in RENDERERS:
        raise _fail(f"unknown output format {out.suffix!r}: use .svg, .tex, .dot or .txt")
    tree = _tree_for_drawing(file)
    statuses = _read_snapshot(status, tree) if status is not None else None
    try:
        out.write_text(render(tree, fmt, statuses), encoding="utf-8")
    except OSError as exc:
        raise _fail(f"cannot write {out}: {exc.strerror or exc}") from None
    typer.echo(f"wrote {out}")


@app.command("simulate")
def simulate(
    file: Annotated[Path, typer.Argument(help="Tree file.")],
    script: Annotated[Path | None, typer.Option("--script", help="TOML script of leaf statuses.")] = None,
    ticks: Annotated[int, typer.Option("--ticks", min=1, help="Ticks to run.")] = 10,
    interval: Annotated[float, typer.Option("--interval", min=0, help="Simulated ms between ticks.")] = 100.0,
    json_out: Annotated[bool, typer.Option("--json", help="One JSON line per tick, then a summary line.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="Print only the summary line.")] = False,
    default_leaf: Annotated[
        str | None, typer.Option("--default-leaf", help="Status of unscripted leaves: success|failure|running.")
    ] = None,
) -> None:
    """The seed's debug mode: tick the tree with scripted leaf statuses and show every tick."""
    from robot_agent.bt.errors import TreeFileError
    from robot_agent.bt.simulate import Script, ScriptError, Simulator
    from robot_agent.bt.status import IDLE, SKIPPED, parse_status

    try:
        default = parse_status(default_leaf) if default_leaf is not None else None
        if default in (IDLE, SKIPPED):
            raise ValueError(f"{default_leaf} is not a leaf status: use success, failure or running")
        sim = Simulator(_load(file), Script.load(script) if script else None, interval_ms=interval, default=default)
    except TreeFileError as exc:
        for problem in exc.problems:
            typer.echo(str(problem), err=True)
        raise typer.Exit(1) from None
    except (ScriptError, ValueError) as exc:
        raise _fail(str(exc)) from None
    console = None
    if not (json_out or quiet):
        from rich.console import Console

        from robot_agent.bt.render import to_rich

        console = Console()
    for report in sim.run(ticks):
        if quiet:
            continue
        if json_out:
            sys.stdout.write(json.dumps(report.as_json()) + "\n")
        else:
            from robot_agent.bt.status import NAMES

            snap = sim.tree.snapshot()
            console.print(to_rich(sim.tree, snap, title=f"∅ tick {report.tick}: {NAMES[report.root]}"))
    sys.stdout.write(json.dumps(sim.summary(ticks)) + "\n")


@app.command("convert")
def convert(
    file: Annotated[Path, typer.Argument(help="A BehaviorTree.CPP version 3 (or 4) tree file.")],
    out: Annotated[Path, typer.Option("-o", "--out", help="The version 4 file to write.")],
) -> None:
    """Write a version 3 file as BehaviorTree.CPP version 4, with the renames BehaviorTree.CPP's converter
    applies (SequenceStar, SubTree and SubTreePlus and their ports); includes are written inline."""
    from robot_agent.bt.xml_io import dumps

    if not file.is_file():
        raise _fail(f"{file}: no such file")
    doc = _load(file)
    fatal = [p for p in doc.problems if "malformed XML" in p.message or "top element" in p.message]
    if fatal or not doc.trees:
        for problem in fatal or doc.problems:
            typer.echo(str(problem), err=True)
        raise typer.Exit(1)
    try:
        out.write_text(dumps(doc), encoding="utf-8")
    except OSError as exc:
        raise _fail(f"cannot write {out}: {exc.strerror or exc}") from None
    typer.echo(f"wrote {out}")
