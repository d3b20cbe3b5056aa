"""``btfleet station``, ``btfleet tasks ...`` and ``btfleet help ...``: run a station and talk to stations.

Heavy imports stay inside the commands, so ``btfleet --help`` stays quick.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from fleet.cli import options

tasks_app = typer.Typer(help="Submit tasks to stations and see what became of them.", no_args_is_help=True)
help_app = typer.Typer(help="Help calls that robots sent, as stations recorded them.", no_args_is_help=True)

Timeout = Annotated[float, typer.Option("--timeout", help="Seconds to wait for stations to answer.")]


def _fail(message: str, code: int = 1) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def station(
    id_: Annotated[str, typer.Option("--id", help="Station id, e.g. s1 (task ids become s1-0001, ...).")],
    pose: Annotated[str, typer.Option("--pose", help="Station pose X,Y[,THETA] in metres/radians.")],
    docks: Annotated[int, typer.Option("--docks", help="Number of charging docks.", min=0, max=1000)] = 2,
    db: Annotated[Path | None, typer.Option("--db", help="SQLite database (default ./station-<id>.db).")] = None,
    bounds: Annotated[
        str | None, typer.Option("--bounds", help="XMIN,YMIN,XMAX,YMAX tasks must lie in (default: the world's map).")
    ] = None,
    tasks_file: Annotated[
        Path | None, typer.Option("--tasks", help="TOML file of [[task]] tables submitted at start (once).")
    ] = None,
    bid_window: Annotated[float, typer.Option("--bid-window", help="Longest bid window (sim s).")] = 2.0,
    award_retry: Annotated[float, typer.Option("--award-retry", help="Re-send an award after (sim s).")] = 0.5,
    award_attempts: Annotated[
        int, typer.Option("--award-attempts", help="Awards sent before the next bidder.", min=1, max=1000)
    ] = 10,
    backoff_base: Annotated[float, typer.Option("--backoff-base", help="First back-off after no bid (sim s).")] = 1.0,
    backoff_max: Annotated[float, typer.Option("--backoff-max", help="Longest back-off (sim s).")] = 30.0,
    max_parallel: Annotated[int, typer.Option("--max-parallel", help="Auction rounds at once.", min=1, max=10000)] = 8,
    max_rounds: Annotated[
        int, typer.Option("--max-rounds", help="Fail a task after N rounds (0: never).", min=0, max=1_000_000)
    ] = 0,
    robot_capacity: Annotated[
        int,
        typer.Option("--robot-capacity", help="Tasks a robot may hold: 1 under way + queued (1: one).", min=1, max=2),
    ] = 2,
    joint: Annotated[
        bool, typer.Option("--joint/--no-joint", help="Award rounds that close in the same step jointly.")
    ] = True,
    sync: Annotated[str, typer.Option("--sync", help="SQLite synchronous mode: FULL or NORMAL.")] = "FULL",
    lease_ms: Annotated[int | None, typer.Option("--lease-ms", help="Zenoh transport lease (ms).")] = None,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
) -> None:
    """Run a station: task intake, auctions, charging docks and help calls, on a durable database."""
    from protocol.logs import setup_logging
    from protocol.messages import Pose
    from protocol.transport import TransportError, check_certificate
    from station.auctioneer import AuctionConfig
    from station.intake import IntakeError, parse_bounds
    from station.scenario import ScenarioError, load_tasks
    from station.server import StationConfig, StationServer
    from station.store import StoreError

    setup_logging(f"station {id_}", log_level, log_json)
    try:
        from protocol.keys import check_name

        check_name("station id", id_)
        parts = [float(v) for v in pose.split(",")]
        if len(parts) not in (2, 3):
            raise ValueError
    except ValueError as exc:
        _fail(str(exc) if "station id" in str(exc) else f"--pose {pose!r} is not X,Y[,THETA]")
    problem = _pose_problem(parts) or _timing_problem(
        {"--bid-window": bid_window, "--award-retry": award_retry, "--backoff-base": backoff_base},
        backoff_max,
    )
    if problem:
        _fail(problem, 2)
    try:
        cfg = StationConfig(
            fleet=fleet,
            id=id_,
            pose=Pose(x=parts[0], y=parts[1], theta=parts[2] if len(parts) == 3 else 0.0),
            docks=docks,
            db=db or Path(f"station-{id_}.db"),
            bounds=parse_bounds(bounds) if bounds else None,
            auction=AuctionConfig(
                bid_window_s=bid_window,
                award_retry_s=award_retry,
                award_attempts=award_attempts,
                backoff_base_s=backoff_base,
                backoff_max_s=backoff_max,
                max_parallel=max_parallel,
                max_rounds=max_rounds,
                robot_capacity=robot_capacity,
                joint=joint,
            ),
            sync=sync,
        )
        preload = load_tasks(tasks_file) if tasks_file else []
        settings = options.transport_settings(connect, listen, mode, lease_ms)
        check_certificate(settings, "station", id_)
        server = StationServer(cfg, settings)
        if preload:
            server.preload(preload, tasks_file.name)
    except (IntakeError, ScenarioError, StoreError, TransportError) as exc:
        _fail(str(exc))
    server.run()


@tasks_app.command("submit")
def submit(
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
    timeout: Timeout = 3.0,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
) -> None:
    """Submit a task; prints its id once the station has committed it."""
    import os
    import time

    import msgspec

    from protocol import keys
    from protocol.messages import ErrorReply, SubmitReply, TaskSubmission
    from station.intake import IntakeError, parse_capabilities, parse_point, parse_subtasks

    try:
        sub = TaskSubmission(
            start=parse_point(start, "--start"),
            goal=parse_point(goal, "--goal"),
            requirements=parse_capabilities(requires or []),
            priority=priority,
            body=parse_subtasks(subtasks) if subtasks else [],
            release_time=release,
            client_ref=f"cli-{os.getpid()}-{time.time_ns()}",  # retry identity only, never a task id
        )
        sub = msgspec.msgpack.decode(msgspec.msgpack.encode(sub), type=TaskSubmission)  # apply the schema's limits
    except IntakeError as exc:
        _fail(str(exc))
    except msgspec.ValidationError as exc:
        _fail(f"bad task: {exc}")
    with _client(fleet, connect, listen, mode) as node:
        target = station_id or _pick_station(node)
        for _ in range(3):  # the same client_ref makes a retry safe
            answers = node.query(keys.SUBMIT, target, sub, timeout=timeout)
            if answers:
                break
        else:
            _fail(f"station {target} did not answer within {timeout:g} s (3 tries)")
        reply = answers[0]
        if isinstance(reply, ErrorReply):
            _fail(reply.error)
        assert isinstance(reply, SubmitReply)
        if not reply.ok:
            _fail(f"station {reply.station} refused the task: {reply.error}")
        typer.echo(reply.task_id)


@tasks_app.command("list")
def list_tasks(
    state: Annotated[list[str] | None, typer.Option("--state", help="Only tasks in this state (repeatable).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="One JSON object per task.")] = False,
    timeout: Timeout = 2.0,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
) -> None:
    """List the tasks of every live station."""
    from protocol.messages import TaskQuery, TaskState

    try:
        states = [TaskState(s) for s in state or []]
    except ValueError:
        _fail(f"unknown state in {state}: use {', '.join(s.value for s in TaskState)}")
    with _client(fleet, connect, listen, mode) as node:
        lists = _ask_tasks(node, TaskQuery(states=states), timeout)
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
            f"({h.start.x:g}, {h.start.y:g}) -> ({h.goal.x:g}, {h.goal.y:g})" + (f"  [{r.reason}]" if r.reason else "")
        )


@tasks_app.command("show")
def show(
    task_id: Annotated[str, typer.Argument(help="Task id, e.g. s1-0007.")],
    timeout: Timeout = 2.0,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
) -> None:
    """Show one task: header, sub-tasks with done flags, state, holder and round."""
    import json

    import msgspec

    from protocol.codec import to_jsonable
    from protocol.messages import TaskQuery

    try:
        query = msgspec.msgpack.decode(msgspec.msgpack.encode(TaskQuery(task_id=task_id)), type=TaskQuery)
    except msgspec.ValidationError:
        _fail(f"{task_id!r} is not a task id (e.g. s1-0007)")
    with _client(fleet, connect, listen, mode) as node:
        lists = _ask_tasks(node, query, timeout)
    found = [(tl.station, r) for tl in lists for r in tl.tasks]
    if not found:
        _fail(f"no live station knows task {task_id}")
    st, r = found[0]
    typer.echo(json.dumps({"station": st, **to_jsonable(_record_dict(r))}, indent=2))


@tasks_app.command("audit")
def audit(
    db: Annotated[Path, typer.Option("--db", help="A station's SQLite database.")],
    task_id: Annotated[str | None, typer.Argument(help="Only this task.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="One JSON object per event.")] = False,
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
def help_list(
    robot: Annotated[str | None, typer.Option("--robot", help="Only this robot's calls.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="One JSON object per call.")] = False,
    timeout: Timeout = 2.0,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
) -> None:
    """List the help calls every live station recorded."""
    from protocol import keys
    from protocol.codec import to_json
    from protocol.messages import ErrorReply, HelpList, HelpQuery

    with _client(fleet, connect, listen, mode) as node:
        answers = node.query(keys.HELP_LIST, "*", HelpQuery(robot=robot), timeout=timeout)
    lists = [a for a in answers if isinstance(a, HelpList)]
    for a in answers:
        if isinstance(a, ErrorReply):
            typer.echo(f"warning: {a.error}", err=True)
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
def _pose_problem(parts: list[float]) -> str | None:
    """Why a station pose cannot go on the wire (receivers refuse NaN and absurd coordinates), or None."""
    import math

    if not all(math.isfinite(v) for v in parts) or max(abs(v) for v in parts[:2]) > 1e6 or abs(parts[-1]) > 1e3:
        return f"--pose {','.join(f'{v:g}' for v in parts)}: coordinates must be finite, within ±1e6 m"
    return None


def _timing_problem(seconds: dict[str, float], backoff_max: float) -> str | None:
    """Why an auction timing option is absurd (negative, zero, NaN, over a day), or None."""
    import math

    for name, value in {**seconds, "--backoff-max": backoff_max}.items():
        if not (math.isfinite(value) and 0 < value <= 86400):
            return f"{name} {value:g}: must be a number of simulated seconds in (0, 86400]"
    if backoff_max < seconds["--backoff-base"]:
        return f"--backoff-max {backoff_max:g} is shorter than --backoff-base {seconds['--backoff-base']:g}"
    return None


def _client(fleet, connect, listen, mode):
    import os

    from protocol.transport import Node, TransportError

    try:
        return Node(options.transport_settings(connect, listen, mode), fleet, "client", f"cli-{os.getpid()}")
    except TransportError as exc:
        _fail(str(exc))


def _pick_station(node) -> str:
    ids = sorted(
        str(r.ok.key_expr).split("/")[3]
        for r in node.session.liveliness().get(node.keys.alive_all("station"), timeout=2.0)
        if r.ok is not None
    )
    if not ids:
        _fail(f"no station is alive in fleet {node.keys.fleet!r} (start one with `btfleet station`)")
    return ids[0]


def _ask_tasks(node, query, timeout):
    from protocol import keys
    from protocol.messages import ErrorReply, TaskList

    answers = node.query(keys.TASKS, "*", query, timeout=timeout)
    for a in answers:
        if isinstance(a, ErrorReply):
            typer.echo(f"warning: {a.error}", err=True)
    lists = [a for a in answers if isinstance(a, TaskList)]
    if not lists:
        _fail(f"no station answered in fleet {node.keys.fleet!r} within {timeout:g} s")
    return lists


def _builtins(obj) -> dict:
    import msgspec

    return msgspec.to_builtins(obj)


def _record_dict(r) -> dict:
    d = _builtins(r)
    d.pop("version", None)
    return d


if __name__ == "__main__":  # pragma: no cover
    sys.exit(typer.main.get_command(tasks_app)())
