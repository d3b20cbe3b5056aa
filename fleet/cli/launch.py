"""``btfleet up | ps | logs | down``: compose-like process groups without Docker.

``up FLEET.toml`` starts the fleet file's processes under a supervisor (detached
unless ``--foreground``); the others find the fleet through its run directory
(``--run-dir``, ``--file FLEET.toml``, ``$BTFLEET_RUN_DIR``, or the only one
under ``./runs``), so they work from any terminal.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

RunDirOpt = Annotated[
    Path | None,
    typer.Option("--run-dir", envvar="BTFLEET_RUN_DIR", help="Run directory (default: from --file, or ./runs/*)."),
]
FileOpt = Annotated[
    Path | None, typer.Option("--file", help="Fleet file whose run directory to use (instead of --run-dir).")
]


def _fail(text: str, code: int = 1) -> typer.Exit:
    typer.echo(f"error: {text}", err=True)
    return typer.Exit(code)


def _run(run_dir: Path | None, fleet_file: Path | None):
    from fleet.launch.control import ControlError, find_run_dir
    from fleet.launch.fleetfile import FleetFileError, load

    try:
        if run_dir is None and fleet_file is not None:
            run_dir = Path(load(fleet_file).run_dir)
        return find_run_dir(run_dir)
    except (ControlError, FleetFileError) as exc:
        raise _fail(str(exc), 2) from None


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    s = int(seconds)
    if s < 60:
        return f"{seconds:.1f}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


def _table(state: dict[str, Any]) -> str:
    sup = state["supervisor"]
    alive = "alive" if sup.get("alive", True) else "gone"
    head = f"fleet {state['fleet']}  run dir {state['run_dir']}  supervisor pid {sup['pid']} ({sup['state']}, {alive})"
    if sup.get("error"):
        head += f"\n  error: {sup['error']}"
    if state.get("liveliness_error"):
        head += f"\n  liveliness: {state['liveliness_error']}"
    rows = [("NAME", "GROUP", "PID", "STATE", "UPTIME", "RESTARTS", "EXIT", "ALIVE")]
    for p in state["processes"]:
        live = p.get("liveliness")
        token = "-" if not p.get("alive") else ("?" if live is None else ("yes" if live else "no"))
        st = p["state"] + (
            f" ({p['next_start_in']:.1f}s)" if p["state"] == "backoff" and p.get("next_start_in") else ""
        )
        code = "-" if p.get("exit_code") is None else str(p["exit_code"])
        rows.append((p["name"], p["group"], str(p["pid"] or "-"), st, _duration(p.get("uptime_s")),
                     str(p["restarts"]), code, token))  # fmt: skip
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    if state.get("other_tokens"):
        lines.append(f"other live members: {', '.join(state['other_tokens'])}")
    return head + "\n" + "\n".join(lines)


def _write_acl(plan, directory: Path, fleet_file: Path) -> None:
    """``up --acl``: the router's access control for the plan's members, and each member's TLS client file."""
    from fleet.launch.acl import AclError, members, write_all

    try:
        write_all(members([plan]), directory / "zenoh-router.json5", directory, str(fleet_file))
    except AclError as exc:
        raise _fail(f"--acl: {exc}", 2) from None
    except OSError as exc:
        raise _fail(f"--acl: cannot write {exc.filename}: {exc.strerror}", 2) from None


def up(
    fleet_file: Annotated[Path, typer.Argument(help="Fleet file (TOML): see deploy/single-host.toml.")],
    run_dir: Annotated[Path | None, typer.Option("--run-dir", help="Run directory (default from the file).")] = None,
    foreground: Annotated[bool, typer.Option("--foreground", help="Supervise here until Ctrl-C.")] = False,
    only: Annotated[
        list[str] | None, typer.Option("--only", help="Start only this process or table (and what it waits for).")
    ] = None,
    acl: Annotated[
        Path | None,
        typer.Option(
            "--acl", help="First write DIR/zenoh-router.json5 (this file's access control) and DIR/<id>.json5."
        ),
    ] = None,
) -> None:
    """Start a fleet file's processes under a supervisor, in dependency order."""
    from fleet.launch.control import ControlError, start_detached, status, tail_lines
    from fleet.launch.fleetfile import FleetFileError, load
    from fleet.launch.fleetfile import only as only_some

    try:
        full = load(fleet_file, run_dir=run_dir)
        if acl is not None:  # from the whole file, so that --only never leaves a member out
            _write_acl(full, acl, fleet_file)
        plan = only_some(full, only or [])
    except FleetFileError as exc:
        raise _fail(str(exc), 2) from None
    if foreground:
        from fleet.launch.daemon import supervise
        from fleet.launch.rundir import RunDir

        run = RunDir(plan.run_dir)
        if run.supervised():
            raise _fail(f"{run.path} is already supervised: `btfleet down --run-dir {run.path}` first")
        run.write_plan(plan)
        raise typer.Exit(supervise(run, plan, foreground=True, echo=sys.stderr))
    try:
        state = start_detached(plan)
    except ControlError as exc:
        raise _fail(str(exc)) from None
    from fleet.launch.rundir import RunDir

    if state["supervisor"]["state"] == "running":
        state = status(RunDir(plan.run_dir), liveliness=False)
    typer.echo(_table(state))
    if state["supervisor"]["state"] != "running":
        for proc in state["processes"]:
            if proc["state"] == "failed":
                typer.echo(f"--- last lines of {proc['name']} ({proc['log']}):", err=True)
                typer.echo("".join(tail_lines(Path(proc["log"]), 15)).rstrip(), err=True)
        raise typer.Exit(1)


def ps(
    run_dir: RunDirOpt = None,
    fleet_file: FileOpt = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the state as JSON.")] = False,
    no_liveliness: Annotated[bool, typer.Option("--no-liveliness", help="Do not ask the router.")] = False,
) -> None:
    """Show each process: PID, state, uptime, restarts, exit status and Zenoh liveliness."""
    from fleet.launch.control import ControlError, status

    run = _run(run_dir, fleet_file)
    try:
        state = status(run, liveliness=not no_liveliness)
    except ControlError as exc:
        raise _fail(str(exc), 2) from None
    typer.echo(json.dumps(state, indent=2) if json_out else _table(state))


def logs(
    name: Annotated[str, typer.Argument(help="Process name (robot@r1), or 'supervisor'.")],
    run_dir: RunDirOpt = None,
    fleet_file: FileOpt = None,
    follow_: Annotated[bool, typer.Option("--follow", "-f", help="Keep printing until the fleet stops.")] = False,
    lines: Annotated[int, typer.Option("--lines", "-n", help="How many last lines to print first.")] = 50,
) -> None:
    """Print a process's log (its stdout and stderr, across restarts)."""
    from fleet.launch.control import follow, tail_lines

    run = _run(run_dir, fleet_file)
    path = run.log_of(name)
    if path is None:
        try:
            known = ", ".join(p.name for p in run.read_plan().processes)
        except (OSError, ValueError):
            known = "?"
        raise _fail(f"no process named {name!r} in {run.path} (known: {known}, supervisor)", 2)
    sys.stdout.write("".join(tail_lines(path, lines)))
    sys.stdout.flush()
    if follow_:
        try:
            for chunk in follow(path, run):
                sys.stdout.write(chunk)
                sys.stdout.flush()
        except KeyboardInterrupt:
            pass


def down(
    run_dir: RunDirOpt = None,
    fleet_file: FileOpt = None,
    timeout: Annotated[
        float | None, typer.Option("--timeout", help="Seconds to wait for the supervisor before killing it.")
    ] = None,
) -> None:
    """Stop the fleet: SIGTERM in reverse start order, SIGKILL after the grace period, nothing left behind."""
    from fleet.launch.control import ControlError, stop

    run = _run(run_dir, fleet_file)
    try:
        report = stop(run, timeout)
    except ControlError as exc:
        raise _fail(str(exc), 2) from None
    if report["supervisor"] is None and not report["killed"]:
        typer.echo(f"nothing running in {run.path}")
    else:
        if report["supervisor"] is not None:
            typer.echo(f"stopped the supervisor (pid {report['supervisor']}) and its processes")
        if report["killed"]:
            typer.echo(f"stopped by hand (their supervisor was gone): {', '.join(report['killed'])}")
    if report["left"]:
        raise _fail(f"still running: {', '.join(report['left'])}")


def register(app: typer.Typer) -> None:
    """Add ``up``, ``ps``, ``logs`` and ``down`` to the top-level ``btfleet`` app."""
    app.command("up")(up)
    app.command("ps")(ps)
    app.command("logs")(logs)
    app.command("down")(down)
