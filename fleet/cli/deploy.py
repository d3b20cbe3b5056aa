"""``btfleet deploy ...``: what a deployment needs besides the fleet file (``fleet.launch.acl``).

``deploy acl FLEET.toml --out zenoh-router.json5`` writes the router configuration whose access control
holds every member to its own keys; ``deploy members`` prints the certificate names to issue
(``deploy/certs/make-test-certs.sh DIR $(btfleet deploy members FLEET.toml)``); ``deploy table``
prints the permissions table of docs/security.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Deployment files generated from fleet files: router access control, certificates.")

FleetFiles = Annotated[list[Path], typer.Argument(help="Fleet files (TOML) whose members get rights.")]
Certs = Annotated[
    str, typer.Option("--certs", help="Directory of ca.pem, router.pem and <name>.pem, as the processes see it.")
]


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(2)


def _members(fleet_files: list[Path]):
    from fleet.launch.acl import AclError, members
    from fleet.launch.fleetfile import FleetFileError, load

    try:
        return members([load(f) for f in fleet_files])
    except (FleetFileError, AclError) as exc:
        raise _fail(str(exc)) from None


@app.command("acl")
def acl(
    fleet_files: FleetFiles,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Router configuration to write (JSON5; required).")
    ] = None,
    certs: Certs = "deploy/certs",
    listen: Annotated[
        list[str] | None, typer.Option("--listen", help="Router endpoint (repeatable; default tls/127.0.0.1:7448).")
    ] = None,
    routers: Annotated[
        list[str] | None, typer.Option("--router", help="Certificate name of a router (default router-a, router-b).")
    ] = None,
    operators: Annotated[
        list[str] | None, typer.Option("--operator", help="May watch and submit tasks (default: operator).")
    ] = None,
    observers: Annotated[list[str] | None, typer.Option("--observer", help="May watch (default: observer).")] = None,
    clients: Annotated[
        Path | None, typer.Option("--clients", help="Also write DIR/<name>.json5 for each member, operator, observer.")
    ] = None,
    output: Annotated[Path | None, typer.Option("--output", hidden=True)] = None,  # the old name of --out
) -> None:
    """Write the Zenoh router configuration in which each fleet member may speak only as itself."""
    from fleet.launch import acl as gen

    output = out or output
    if output is None:
        raise typer.BadParameter("give the router configuration file to write", param_hint="--out")
    found = _members(fleet_files)
    try:
        written = gen.write_all(
            found, output, clients, ", ".join(str(f) for f in fleet_files), certs, listen or ["tls/127.0.0.1:7448"],
            routers or gen.ROUTERS, operators or gen.OPERATORS, observers or gen.OBSERVERS,
        )  # fmt: skip
    except gen.AclError as exc:
        raise _fail(str(exc)) from None
    except OSError as exc:
        raise _fail(f"cannot write {exc.filename}: {exc.strerror}") from None
    names = ", ".join(dict.fromkeys(m.cn for m in found))
    typer.echo(f"wrote {len(written)} file(s): {output}{f' and {clients}/' if clients else ''} (members: {names})")


@app.command("members")
def members(fleet_files: FleetFiles) -> None:
    """Print the certificate name of each fleet member, one per line (the world's is ``world``)."""
    for cn in dict.fromkeys(m.cn for m in _members(fleet_files)):
        typer.echo(cn)


@app.command("table")
def table() -> None:
    """Print the Markdown table of what each role may publish, read, answer, ask and watch."""
    from fleet.launch.acl import permissions_table

    typer.echo(permissions_table(), nl=False)
