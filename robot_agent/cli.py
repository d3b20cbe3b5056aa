"""``btfleet robot``: run one robot process (behavior tree, CID, bidder) against the world.

Heavy imports (numpy, the planner, the CID) stay inside the command so ``btfleet --help`` stays quick;
torch is never imported here (only the CID's training thread does, when it retrains).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated

import typer

from protocol import options

_CAPABILITY = re.compile(r"^[a-z][a-z0-9_]{0,31}$")


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _capabilities(text: str) -> tuple[str, ...]:
    caps = tuple(c.strip() for c in text.split(",") if c.strip())
    for c in caps:
        if not _CAPABILITY.match(c):
            _fail(f"--capabilities: {c!r} is not a capability name (lower-case letters, digits, '_')")
    return caps


def _pose(text: str | None):
    if text is None:
        return None
    from protocol.messages import Pose

    try:
        parts = [float(v) for v in text.split(",")]
        if len(parts) not in (2, 3):
            raise ValueError
        return Pose(x=parts[0], y=parts[1], theta=parts[2] if len(parts) == 3 else 0.0)
    except ValueError:
        _fail(f"--spawn {text!r} is not X,Y[,THETA] in metres/radians")


def robot(
    id_: Annotated[str, typer.Option("--id", help="Robot id, e.g. r1.")],
    tree: Annotated[
        Path | None, typer.Option("--tree", help="BehaviorTree.CPP v4 XML (default: the shipped tree).")
    ] = None,
    cid_db: Annotated[
        str | None, typer.Option("--cid-db", help="CID SQLite file (default ./robot-<id>.cid.db).")
    ] = None,
    cid_arch: Annotated[
        str, typer.Option("--cid-arch", help="CID network: default or paper (4-20-20-2 linear).")
    ] = "default",
    capabilities: Annotated[
        str, typer.Option("--capabilities", help="Comma-separated capabilities, e.g. lift,handover.")
    ] = "",
    max_v: Annotated[float, typer.Option("--max-v", help="Top speed, m/s.", min=0.01, max=10)] = 0.5,
    max_w: Annotated[float, typer.Option("--max-w", help="Top turn rate, rad/s.", min=0.01, max=20)] = 1.5,
    radius: Annotated[float, typer.Option("--radius", help="Body radius, m.", min=0.01, max=5)] = 0.25,
    spawn: Annotated[
        str | None, typer.Option("--spawn", help="Where to appear: X,Y[,THETA] (default: the world picks).")
    ] = None,
    battery_pct: Annotated[
        float | None, typer.Option("--battery-pct", help="Initial charge, % (scenarios).", min=0, max=100)
    ] = None,
    battery_wh: Annotated[
        float | None, typer.Option("--battery-wh", help="Battery capacity, Wh (scenarios).", min=0.001)
    ] = None,
    battery_health: Annotated[
        float | None, typer.Option("--battery-health", help="Usable share of the capacity.", min=0.01, max=1)
    ] = None,
    retrain_min_rows: Annotated[
        int, typer.Option("--retrain-min-rows", help="Fewest CID rows worth a retraining.", min=1)
    ] = 20,
    retrain_epochs: Annotated[int, typer.Option("--retrain-epochs", help="Most epochs per retraining.", min=1)] = 100,
    check_period: Annotated[
        float, typer.Option("--check-period", help="CanContinue/CanReturn refresh, sim s.", min=0)
    ] = 1.0,
    queue_depth: Annotated[
        int, typer.Option("--queue-depth", help="Tasks to queue after the one under way (0 or 1).", min=0, max=1)
    ] = 1,
    stuck_s: Annotated[
        float, typer.Option("--stuck-after", help="No 0.5 m of progress for this long: call help.", min=1)
    ] = 30.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the robot's random choices (CID training).")] = 0,
    field_cache: Annotated[
        str | None,
        typer.Option(
            "--field-cache",
            envvar="BTFLEET_FIELD_CACHE",
            help="Directory the robots of a run share planning distance fields through (btfleet run sets one).",
        ),
    ] = None,
    lease_ms: Annotated[int | None, typer.Option("--lease-ms", help="Zenoh transport lease (ms).")] = None,
    fleet: options.Fleet = "default",
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
) -> None:
    """Run a robot: its behavior tree, CID bids, task execution, transfers, help calls and recharging."""  # fmt: skip
    import signal
    import threading

    from protocol.keys import KeyGrammarError, check_name
    from protocol.logs import setup_logging
    from protocol.transport import TransportError

    try:
        check_name("robot id", id_)
    except KeyGrammarError as exc:
        _fail(str(exc))
    if cid_arch not in ("default", "paper"):
        _fail(f"--cid-arch {cid_arch!r}: use default or paper")
    if tree is not None and not tree.is_file():
        _fail(f"--tree {tree}: no such file")
    setup_logging(f"robot {id_}", log_level, log_json)

    from .memory import limit_arenas

    limit_arenas()  # before Zenoh starts its threads

    from .agent import RobotAgent, RobotConfig
    from .bt.errors import BTError
    from .platform import PlatformError

    config = RobotConfig(
        fleet=fleet,
        id=id_,
        tree=tree,
        cid_db=cid_db or f"robot-{id_}.cid.db",
        cid_arch=cid_arch,
        capabilities=_capabilities(capabilities),
        max_v=max_v,
        max_w=max_w,
        radius=radius,
        spawn=_pose(spawn),
        battery_capacity_wh=battery_wh,
        battery_health=battery_health,
        initial_battery_pct=battery_pct,
        retrain_min_rows=retrain_min_rows,
        retrain_epochs=retrain_epochs,
        check_period_s=check_period,
        queue_depth=queue_depth,
        stuck_s=stuck_s,
        seed=seed,
        field_cache=field_cache or None,
    )
    try:
        agent = RobotAgent(config, options.transport_settings(connect, listen, mode, lease_ms))
    except TransportError as exc:
        _fail(str(exc))
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        agent.start()
    except (PlatformError, BTError, ValueError, OSError) as exc:
        agent.close()
        _fail(f"robot {id_} could not start: {exc}")
    typer.echo(f"robot {id_} ready", err=False)
    try:
        agent.run(stop)
    finally:
        agent.close()
