"""``btfleet tasks ...`` and ``btfleet help ...``: talk to the live stations of a fleet.

Every command here is a client (``options.client_command``): ``--fleet``, ``--connect``, ``--listen``,
``--mode`` and ``--timeout``. ``tasks audit`` reads a station's database and needs none of them. Heavy
imports stay inside the commands, so ``btfleet --help`` stays quick.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from fleet.cli.options import Client, client_command

tasks_app = typer.Typer(help="Submit tasks to stations and see what became of them.", no_args_is_help=True)
help_app = typer.Typer(help="Help calls that robots sent, as stations recorded them.", no_args_is_help=True)

JsonOut = Annotated[bool, typer.Option("--json", help="One JSON object per line.")]


def _fail(message: str, code: int = 1) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


@tasks_app.command("submit")
@client_command(timeout=3.0)
def submit(
    client: Client,
    start: Annotated[str, typer.Option("--start", help="Task start X,Y (m).")],
    goal: Annotated[str, typer.Option("--goal", help="Task goal X,Y (m).")],
    requires: Annotated[
        list[str] | None, typer.Option("--requires", help="Required capability (repeatable or comma-separated).")
    ] = None,
    priority: Annotated[int, typer.Option("--priority", help="0..1000; higher is auctioned first.")] = 0,
    subtasks: Annotated[
        str | None, typer.Option("--subtasks", help='Body, e.g. "goto:1,2;pick;goto:5,5;drop;wait:10".')
    ] = None,
    release: Annotated[float, typer.Option("--release", help="Not auctioned before this sim time (s).")] = 0.0,
    station_id: Annotated[
        str | None, typer.Option("--station", help="Station to submit to (default: the live one with lowest id).")
    ] = None,
) -> None:
    """Submit a task; prints its id once the station has committed it."""
    from protocol import keys
    from protocol.messages import ErrorReply, SubmitReply

    sub = _submission(start, goal, requires, priority, subtasks, release)
    with _node(client) as node:
        target = station_id or _pick_station(node)
        for _ in range(3):  # the same client_ref makes a retry safe
            answers = node.query(keys.SUBMIT, target, sub, timeout=client.timeout)
            if answers:
                break
        else:
            _fail(f"station {target} did not answer within {client.timeout:g} s (3 tries)")
        reply = answers[0]
        if isinstance(reply, ErrorReply):
            _fail(reply.error)
        assert isinstance(reply, SubmitReply)
        if not reply.ok:
            _fail(f"station {reply.station} refused the task: {reply.error}")
        typer.echo(reply.task_id)
        if reply.warning:  # accepted all the same: the id on stdout, the warning on stderr
            typer.echo(f"warning: {reply.warning}", err=True)


def _submission(start, goal, requires, priority, subtasks, release):
    """The TaskSubmission of ``tasks submit``, within the schema's limits, or a one-line error."""
    import os
    import time

    import msgspec

    from protocol.messages import Point, TaskSubmission
    from protocol.messages.common import validation_reason
    from station.intake import IntakeError, parse_capabilities, parse_subtasks

    try:
        sub = TaskSubmission(
            start=Point.parse(start, "--start"),
            goal=Point.parse(goal, "--goal"),
            requirements=parse_capabilities(requires or []),
            priority=priority,
            body=parse_subtasks(subtasks) if subtasks else [],
            release_time=release,
            client_ref=f"cli-{os.getpid()}-{time.time_ns()}",  # retry identity only, never a task id
        )
        return msgspec.msgpack.decode(msgspec.msgpack.encode(sub), type=TaskSubmission)  # apply the schema's limits
    except IntakeError as exc:
        _fail(str(exc))
    except msgspec.ValidationError as exc:  # a NaN named as such, not as a broken limit
        _fail(f"bad task: {validation_reason(exc, sub)}")
    except ValueError as exc:
        _fail(f"bad task: {exc}")


@tasks_app.command("list")
@client_command(timeout=2.0)
def list_tasks(
    client: Client,
    state: Annotated[list[str] | None, typer.Option("--state", help="Only tasks in this state (repeatable).")] = None,
    json_out: JsonOut = False,
) -> None:
    """List the tasks of every live station."""
    from protocol.messages import TaskQuery, TaskState

    try:
        states = [TaskState(s) for s in state or []]
    except ValueError:
        _fail(f"unknown state in {state}: use {', '.join(s.value for s in TaskState)}")
    with _node(client) as node:
        lists = _ask_tasks(node, TaskQuery(states=states), client.timeout)
    rows = sorted(((tl.station, r) for tl in lists for r in tl.tasks), key=lambda sr: sr[1].task.header.id)
    if json_out:
        from protocol.codec import to_json

        for st, r in rows:
            typer.echo(to_json({"station": st, **_record_dict(r)}))
        return
    typer.echo(f"{'task':<14}{'state':<14}{'robot':<10}{'round':>5}{'done':>7}  {'prio':>4}  start -> goal")
    for _, r in rows:
        h = r.task.header
        typer.echo(
            f"{h.id:<14}{r.state.value:<14}{r.robot or '-':<10}{r.round:>5}{r.progress:>7.0%}  {h.priority:>4}  "
            f"({h.start.x:g}, {h.start.y:g}) -> ({h.goal.x:g}, {h.goal.y:g})"
            + (f"  [{r.reason}]" if r.reason else "")
            + (f"  last answers: {r.answers}" if r.answers and r.answers not in r.reason else "")
        )


@tasks_app.command("show")
@client_command(timeout=2.0)
def show(
    client: Client,
    task_id: Annotated[str, typer.Argument(help="Task id, e.g. s1-0007.")],
    json_out: Annotated[bool, typer.Option("--json", help="The station's record as JSON, history included.")] = False,
) -> None:
    """Show one task: header, state and holder, sub-tasks with done flags, and its history of rounds."""
    import json

    import msgspec

    from protocol.codec import to_jsonable
    from protocol.messages import TaskQuery

    try:
        query = TaskQuery(task_id=task_id, history=True)
        query = msgspec.msgpack.decode(msgspec.msgpack.encode(query), type=TaskQuery)
    except msgspec.ValidationError:
        _fail(f"{task_id!r} is not a task id (e.g. s1-0007)")
    with _node(client) as node:
        lists = _ask_tasks(node, query, client.timeout)
    found = [(tl.station, r) for tl in lists for r in tl.tasks]
    if not found:
        _fail(f"no live station knows task {task_id}")
    st, r = found[0]
    if json_out:
        typer.echo(json.dumps({"station": st, **to_jsonable(_record_dict(r))}, indent=2))
    else:
        typer.echo(_render(st, r))


@tasks_app.command("audit")
def audit(
    db: Annotated[Path, typer.Option("--db", help="A station's SQLite database.")],
    task_id: Annotated[str | None, typer.Argument(help="Only this task.")] = None,
    json_out: JsonOut = False,
) -> None:
    """Print the append-only event log of a station's database (works with the station stopped)."""
    import dataclasses
    import json

    from station.store import StoreError, read_events

    try:
        events = read_events(db, task_id)
    except StoreError as exc:
        _fail(str(exc))
    for e in events:
        if json_out:
            typer.echo(json.dumps(dataclasses.asdict(e)))
        else:
            typer.echo(
                f"{e.id:>6} t={e.t:<9.3f} {e.task_id:<14}{e.state:<14}{e.robot or '-':<10}r{e.round:<4} {e.reason}"
            )


@help_app.command("list")
@client_command(timeout=2.0)
def help_list(
    client: Client,
    robot: Annotated[str | None, typer.Option("--robot", help="Only this robot's calls.")] = None,
    json_out: JsonOut = False,
) -> None:
    """List the help calls every live station recorded."""
    from protocol import keys
    from protocol.codec import to_json
    from protocol.messages import HelpList, HelpQuery

    with _node(client) as node:
        answers = node.query(keys.HELP_LIST, "*", HelpQuery(robot=robot), timeout=client.timeout)
    _warn_errors(answers)
    lists = [a for a in answers if isinstance(a, HelpList)]
    if not json_out:
        typer.echo(f"{'station':<9}{'robot':<10}{'reason':<16}{'count':>6}  {'where':<18}{'task':<14}state")
    for hl in sorted(lists, key=lambda h: h.station):
        for c in hl.calls:
            if json_out:
                typer.echo(to_json({"station": hl.station, **_builtins(c)}))
            else:
                where = f"({c.x:.2f}, {c.y:.2f})"
                state = "resolved" if c.resolved else "open"
                typer.echo(
                    f"{hl.station:<9}{c.robot:<10}{c.reason:<16}{c.count:>6}  {where:<18}{c.task_id or '-':<14}{state}"
                    + (f"  {c.text}" if c.text else "")
                )


# Helpers ------------------------------------------------------------------------------------------------
def _node(client: Client):
    import os

    from protocol.transport import Node, TransportError

    try:
        return Node(client.settings(), client.fleet, "client", f"cli-{os.getpid()}")
    except TransportError as exc:  # 2 when no router answers, as every command exits
        _fail(str(exc), exc.exit_code)


def _pick_station(node) -> str:
    ids = sorted(
        str(r.ok.key_expr).split("/")[3]
        for r in node.session.liveliness().get(node.keys.alive_all("station"), timeout=2.0)
        if r.ok is not None
    )
    if not ids:
        _fail(f"no station is alive in fleet {node.keys.fleet!r} (start one with `btfleet station`)")
    return ids[0]


def _warn_errors(answers) -> None:
    from protocol.messages import ErrorReply

    for a in answers:
        if isinstance(a, ErrorReply):
            typer.echo(f"warning: {a.error}", err=True)


def _ask_tasks(node, query, timeout):
    from protocol import keys
    from protocol.messages import TaskList

    answers = node.query(keys.TASKS, "*", query, timeout=timeout)
    _warn_errors(answers)
    lists = [a for a in answers if isinstance(a, TaskList)]
    if not lists:
        _fail(f"no station answered in fleet {node.keys.fleet!r} within {timeout:g} s")
    return lists


def _render(station: str, r) -> str:
    """``tasks show``'s human view: the header, state and holder, the sub-tasks with their done flags, then
    the history (every recorded change: round, state, robot and why)."""
    import msgspec

    h = r.task.header
    lines = [
        f"task {h.id} of station {station}: {r.state.value}, round {r.round}, holder {r.robot or '-'}, "
        f"{r.progress:.0%} done (updated t={r.updated:.2f} s)",
        f"  from ({h.start.x:g}, {h.start.y:g}) to ({h.goal.x:g}, {h.goal.y:g}), priority {h.priority}, "
        f"requires {', '.join(h.requirements) or 'nothing'}, created t={h.created:.2f} s",
    ]
    if r.reason:
        lines.append(f"  why: {r.reason}")
    if r.answers and r.answers not in r.reason:
        lines.append(f"  last answers: {r.answers}")
    lines.append("sub-tasks:")
    for i, sub in enumerate(r.task.body):
        fields = {k: v for k, v in msgspec.to_builtins(sub).items() if k not in ("kind", "done")}
        at = f" ({fields.pop('x'):g}, {fields.pop('y'):g})" if "x" in fields else ""
        rest = "".join(f" {k}={v:g}" if isinstance(v, float) else f" {k}={v}" for k, v in fields.items())
        lines.append(f"  [{'x' if sub.done else ' '}] {i + 1}. {type(sub).__name__.lower()}{at}{rest}")
    lines.append("history:" if r.history else "history: none recorded")
    if r.history:
        lines.append(f"  {'t (s)':>9}  {'round':>5}  {'state':<13}{'robot':<10}why")
    for e in r.history:
        lines.append(f"  {e.t:>9.2f}  {e.round:>5}  {e.state.value:<13}{e.robot or '-':<10}{e.reason}")
    return "\n".join(lines)


def _builtins(obj) -> dict:
    import msgspec

    return msgspec.to_builtins(obj)


def _record_dict(r) -> dict:
    d = _builtins(r)
    d.pop("version", None)
    return d


if __name__ == "__main__":  # pragma: no cover
    sys.exit(typer.main.get_command(tasks_app)())
