"""``btfleet world``: run the pymunk world server for one fleet."""

from __future__ import annotations

from typing import Annotated

import typer

from fleet.cli import options
from world_server.params import WorldParams


def world(
    fleet: options.Fleet = "default",
    map_: Annotated[
        str,
        typer.Option("--map", help="Built-in map (paper, warehouse, office: btfleet map list), ROS .yaml or .toml."),
    ] = "paper",
    seed: Annotated[int, typer.Option("--seed", help="Seed of every random choice (obstacles, spawns).")] = 0,
    speed: Annotated[
        float | None, typer.Option("--speed", help="Free-running: simulated seconds per wall second (default 1).")
    ] = None,
    lockstep: Annotated[
        bool, typer.Option("--lockstep", help="Advance a step only when every participant sent StepDone.")
    ] = False,
    dt: Annotated[
        float | None,
        typer.Option("--dt", help=f"Simulated seconds per step (default: the map's world.dt, {WorldParams.dt:g})."),
    ] = None,
    obstacles: Annotated[
        int | None, typer.Option("--obstacles", help="Number of dynamic obstacles (default: the map's zones).")
    ] = None,
    expect: Annotated[
        int, typer.Option("--expect", help="Lockstep: hold step 0 until this many participants joined.")
    ] = 0,
    lockstep_timeout: Annotated[
        float | None,
        typer.Option(
            "--lockstep-timeout",
            help="Lockstep: wall seconds of silence before a participant is evicted "
            f"(default: the map's, {WorldParams.lockstep_timeout:g}).",
        ),
    ] = None,
    max_steps: Annotated[int, typer.Option("--max-steps", help="Stop after this many steps (0: never).")] = 0,
    duration: Annotated[float, typer.Option("--duration", help="Stop at this simulated time (0: never).")] = 0.0,
    ros2: Annotated[
        bool, typer.Option("--ros2", help="Also speak ROS 2 (rmw_zenoh): each robot under /<id>/, /map latched.")
    ] = False,
    ros_domain: Annotated[int, typer.Option("--ros-domain", envvar="ROS_DOMAIN_ID", help="ROS domain id, 0..232.")] = 0,
    lease_ms: options.LeaseMs = None,
    connect: options.Connect = None,
    listen: options.Listen = None,
    mode: options.Mode = None,
    log_level: options.LogLevel = "INFO",
    log_json: options.LogJson = False,
) -> None:
    """Run the world: serve the map and registrations, take velocity commands, publish states and the clock."""
    import dataclasses
    import importlib.util

    from protocol.keys import WORLD_ID
    from protocol.transport import TransportError, check_certificate
    from world_server.maps import MapError, load_map
    from world_server.params import ParamError
    from world_server.server import ServerOptions, serve
    from world_server.world import World

    options.start_logging("world", log_level, log_json)
    _check(lockstep, speed, dt, lockstep_timeout, obstacles, ros_domain)
    if ros2 and importlib.util.find_spec("rosbags") is None:
        typer.echo("error: --ros2 needs the rosbags package: pip install 'btfleet[ros2]'", err=True)
        raise typer.Exit(2)
    try:
        settings = options.transport_settings(connect, listen, mode, lease_ms)
        check_certificate(settings, "world", WORLD_ID)
        wmap = load_map(map_)
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(exc.exit_code) from None
    except (MapError, ParamError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    params = wmap.params
    if dt is not None:
        params = dataclasses.replace(params, world=dataclasses.replace(params.world, dt=dt))
    if lockstep_timeout is not None:
        params = dataclasses.replace(params, world=dataclasses.replace(params.world, lockstep_timeout=lockstep_timeout))
    world_ = World(wmap, seed=seed, params=params, obstacles=obstacles)
    opts = ServerOptions(lockstep=lockstep, speed=speed or 1.0, expect=expect, max_steps=max_steps, duration=duration,
                         ros2=ros2, ros_domain=ros_domain)  # fmt: skip
    try:
        serve(world_, settings, fleet, opts)
    except TransportError as exc:  # the router cannot be reached: one line and the status every command gives
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(exc.exit_code) from None


def _check(lockstep: bool, speed, dt, lockstep_timeout, obstacles, ros_domain: int) -> None:
    """Refuse absurd clock, obstacle and ROS options before anything starts."""
    import math

    if lockstep and speed is not None:
        raise typer.BadParameter("choose --speed (free-running) or --lockstep, not both", param_hint="--speed")
    if speed is not None and not (math.isfinite(speed) and 0 < speed <= 1e6):
        raise typer.BadParameter(f"{speed} is not in (0, 1e6]", param_hint="--speed")
    if dt is not None and not (math.isfinite(dt) and 0 < dt <= 10):
        raise typer.BadParameter(f"{dt} is not in (0, 10] seconds", param_hint="--dt")
    if lockstep_timeout is not None and not (math.isfinite(lockstep_timeout) and 0 < lockstep_timeout <= 86400):
        raise typer.BadParameter(f"{lockstep_timeout} is not in (0, 86400] seconds", param_hint="--lockstep-timeout")
    if obstacles is not None and not 0 <= obstacles <= 10000:
        raise typer.BadParameter(f"{obstacles} is not in 0..10000", param_hint="--obstacles")
    if not 0 <= ros_domain <= 232:
        raise typer.BadParameter(f"{ros_domain} is not in 0..232", param_hint="--ros-domain")
