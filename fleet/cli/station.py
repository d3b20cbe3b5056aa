"""``btfleet station``: run a station (task intake, auctions, charging docks and help calls).

The auction options' defaults are ``AuctionConfig``'s. Heavy imports stay inside the command, so
``btfleet --help`` stays quick.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from fleet.cli import options
from station.rounds import AuctionConfig

_A = AuctionConfig


def _fail(message: str, code: int = 1) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def station(
    id_: Annotated[str, typer.Option("--id", help="Station id, e.g. s1 (task ids become s1-0001, ...).")],
    pose: Annotated[str, typer.Option("--pose", help="Station pose X,Y[,THETA] in metres/radians.")],
    docks: Annotated[int, typer.Option("--docks", help="Number of charging docks.", min=0, max=1000)] = 2,
    db: Annotated[
        Path | None,
        typer.Option("--db", help="SQLite database (default: station-<id>.db in the fleet's data directory, README)."),
    ] = None,
    bounds: Annotated[
        str | None, typer.Option("--bounds", help="XMIN,YMIN,XMAX,YMAX tasks must lie in (default: the world's map).")
    ] = None,
    tasks_file: Annotated[
        Path | None, typer.Option("--tasks", help=r"TOML file of \[\[task]] tables submitted at start (once).")
    ] = None,
    bid_window: Annotated[float, typer.Option("--bid-window", help="Longest bid window (sim s).")] = _A.bid_window_s,
    award_retry: Annotated[
        float, typer.Option("--award-retry", help="Re-send an award after (sim s).")
    ] = _A.award_retry_s,
    award_attempts: Annotated[
        int, typer.Option("--award-attempts", help="Awards sent before the next bidder.", min=1, max=1000)
    ] = _A.award_attempts,
    backoff_base: Annotated[
        float, typer.Option("--backoff-base", help="First back-off after no bid (sim s).")
    ] = _A.backoff_base_s,
    backoff_max: Annotated[float, typer.Option("--backoff-max", help="Longest back-off (sim s).")] = _A.backoff_max_s,
    max_parallel: Annotated[
        int, typer.Option("--max-parallel", help="Auction rounds at once.", min=1, max=10000)
    ] = _A.max_parallel,
    max_rounds: Annotated[
        int, typer.Option("--max-rounds", help="Fail a task after N rounds (0: never).", min=0, max=1_000_000)
    ] = _A.max_rounds,
    stuck_limit: Annotated[
        int,
        typer.Option("--stuck-limit", help='Fail a task after N "stuck" help calls at one goal (0: never).', min=0),
    ] = _A.stuck_limit,
    unmet_deadline: Annotated[
        float,
        typer.Option("--unmet-deadline", help="Fail a task no live robot can do after (sim s; 0: never)."),
    ] = _A.unmet_deadline_s,
    profile: Annotated[
        str,
        typer.Option("--profile", envvar="BTFLEET_PROFILE", help="default, or seed: chapter 3 (docs/profiles.md)."),
    ] = "default",
    robot_capacity: Annotated[
        int | None,
        typer.Option("--robot-capacity", help="Tasks a robot may hold (1: one; 2: one queued).", min=1, max=2),
    ] = None,
    joint: Annotated[
        bool | None,
        typer.Option("--joint/--no-joint", help="Award rounds that close in the same step jointly (profile: yes)."),
    ] = None,
    sync: Annotated[str, typer.Option("--sync", help="SQLite synchronous mode: FULL or NORMAL.")] = "FULL",
    lease_ms: options.LeaseMs = None,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
) -> None:
    """Run a station: task intake, auctions, charging docks and help calls, on a durable database."""
    from protocol import profiles
    from protocol.datadir import station_db
    from protocol.keys import KeyGrammarError
    from protocol.transport import TransportError, check_certificate
    from station.identity import IdTaken
    from station.intake import IntakeError, parse_bounds
    from station.scenario import ScenarioError, load_tasks
    from station.server import StationConfig, StationServer
    from station.store import StoreError

    options.start_logging(f"station {id_}", log_level, log_json)
    where = _identity(id_, pose)
    try:  # the profile's knobs, unless given
        knobs = profiles.values(profile, "station")
    except ValueError as exc:
        _fail(f"--profile: {exc}", 2)
    auction = AuctionConfig(
        bid_window_s=bid_window,
        award_retry_s=award_retry,
        award_attempts=award_attempts,
        backoff_base_s=backoff_base,
        backoff_max_s=backoff_max,
        max_parallel=max_parallel,
        max_rounds=max_rounds,
        stuck_limit=stuck_limit,
        unmet_deadline_s=unmet_deadline,
        robot_capacity=knobs["robot_capacity"] if robot_capacity is None else robot_capacity,
        joint=knobs["joint"] if joint is None else joint,
    )
    problem = _timing_problem(auction) or _sync_problem(sync)
    if problem:
        _fail(problem, 2)
    try:  # every input first: nothing is created before they are checked and the router is reached
        cfg = StationConfig(fleet=fleet, id=id_, pose=where, docks=docks, db=db or station_db(fleet, id_),
                            bounds=parse_bounds(bounds) if bounds else None, auction=auction, sync=sync)  # fmt: skip
        preload = load_tasks(tasks_file) if tasks_file else []
        settings = options.transport_settings(connect, listen, mode, lease_ms)
        check_certificate(settings, "station", id_)
    except TransportError as exc:
        _fail(str(exc), exc.exit_code)
    except (IntakeError, ScenarioError, KeyGrammarError) as exc:
        _fail(str(exc))
    try:
        server = StationServer(cfg, settings)
        if preload:
            server.preload(preload, tasks_file.name)
    except TransportError as exc:  # the router cannot be reached: the same status as every command's
        _fail(str(exc), exc.exit_code)
    except (IntakeError, StoreError, IdTaken) as exc:
        _fail(str(exc))
    server.run()


def _identity(id_: str, pose: str):
    """The station's checked id and its pose, or a one-line error."""
    from protocol.keys import check_name
    from protocol.messages import Pose

    try:
        check_name("station id", id_)
    except ValueError as exc:
        _fail(str(exc))
    try:
        return Pose.parse(pose, "--pose")
    except ValueError as exc:
        _fail(str(exc), 2)


def _sync_problem(sync: str) -> str | None:
    """Why ``--sync`` is not a mode the store opens with (checked before the router, like every option)."""
    return None if sync.upper() in ("FULL", "NORMAL") else f"unknown sync mode {sync!r}: use FULL or NORMAL"


def _timing_problem(auction: AuctionConfig) -> str | None:
    """Why an auction timing option is absurd (negative, zero, NaN, over a day), or None."""
    seconds = {
        "--bid-window": auction.bid_window_s,
        "--award-retry": auction.award_retry_s,
        "--backoff-base": auction.backoff_base_s,
        "--backoff-max": auction.backoff_max_s,
    }
    for name, value in seconds.items():
        if not (math.isfinite(value) and 0 < value <= 86400):
            return f"{name} {value:g}: must be a number of simulated seconds in (0, 86400]"
    if not (math.isfinite(auction.unmet_deadline_s) and 0 <= auction.unmet_deadline_s <= 1e9):
        return f"--unmet-deadline {auction.unmet_deadline_s:g}: must be simulated seconds, 0 (never) or more"
    if auction.backoff_max_s < auction.backoff_base_s:
        return f"--backoff-max {auction.backoff_max_s:g} is shorter than --backoff-base {auction.backoff_base_s:g}"
    return None
