"""``btfleet map ...``: the built-in maps, and writing the generated ones out as ROS map_server files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Built-in maps: list them, or write one out as a ROS map (.yaml + .pgm).", no_args_is_help=True)


@app.command("list")
def list_maps() -> None:
    """The built-in map names (each works as ``--map NAME``)."""
    from world_server.maps import BUILTIN

    for name, what in BUILTIN.items():
        typer.echo(f"{name:10s} {what}")


@app.command("generate")
def generate(
    name: Annotated[str, typer.Argument(help="A generated built-in map: warehouse or office.")],
    out: Annotated[Path, typer.Option("--out", help="Directory to write NAME.yaml, NAME.pgm and NAME.toml into.")],
    force: Annotated[bool, typer.Option("--force", help="Overwrite files of the same name in --out.")] = False,
) -> None:
    """Write NAME.yaml + NAME.pgm (ROS map_server) and NAME.toml (the map's stations and people over it).

    ``--map DIR/NAME.toml`` gives the same world as ``--map NAME``; ``--map DIR/NAME.yaml`` is the bare
    map (``btfleet run`` then draws its stations).
    """
    from world_server import mapgen

    if name not in mapgen.GENERATORS:
        typer.echo(f"error: NAME: no generated map {name!r} (known: {', '.join(mapgen.GENERATORS)})", err=True)
        raise typer.Exit(2)
    if out.exists() and not out.is_dir():
        typer.echo(f"error: --out: {out} is not a directory", err=True)
        raise typer.Exit(2)
    taken = [p.name for p in (out / f"{name}.{ext}" for ext in ("yaml", "pgm", "toml")) if p.exists()]
    if taken and not force:
        typer.echo(f"error: --out: {out} already has {', '.join(taken)} (--force overwrites)", err=True)
        raise typer.Exit(2)
    try:
        written = mapgen.write(mapgen.generate(name), out)
    except OSError as exc:
        typer.echo(f"error: --out: cannot write to {out}: {exc.strerror or exc}", err=True)
        raise typer.Exit(2) from None
    for path in written:
        typer.echo(str(path))
