"""Running one robot process from its options, without typer (``btfleet robot`` and the lean entry point).

``fleet.cli.robot.robot`` (typer) and ``robot_agent.__main__`` (argparse, from a stored copy of the
same options) both end here, so the lean entry point never imports typer or click (about 2.5 MB of a
robot's resident set). A bad option prints ``error: ...`` and exits with status 2, as typer does.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

_CAPABILITY = re.compile(r"^[a-z][a-z0-9_]{0,31}$")


def _fail(message: str, code: int = 2) -> None:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(code)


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
        return Pose.parse(text, "--spawn")
    except ValueError as exc:
        _fail(str(exc))


class _Unbound:
    """Stands in for the skills, checks and facts while a tree file is only built, never ticked: the
    leaves take their callables off it and nothing calls them."""

    def __getattr__(self, name: str) -> _Unbound:
        return _Unbound()

    def __call__(self, *args) -> None:
        return None


def _check_tree(tree: Path | None) -> None:
    """Build ``--tree`` with the robot's own leaves (unbound) before anything is created or sent."""
    if tree is None:
        return
    if not tree.is_file():
        _fail(f"--tree {tree}: no such file")
    from .bt.builder import load_tree
    from .bt.errors import BTError, TreeFileError
    from .leaves import registry

    unbound = _Unbound()
    try:
        load_tree(tree, registry(unbound, unbound, unbound, lambda outcome: 0))
    except TreeFileError as exc:
        _fail("--tree: " + "; ".join(str(p) for p in exc.problems))
    except (BTError, OSError, ValueError) as exc:
        _fail(f"--tree {tree}: {exc}")


def _ros2_settings(platform: str, namespace: str, domain: int, topics, twist_stamped: bool, spawn: bool):
    """``--platform`` and the ``--ros-*`` options, checked before anything starts (ROS 2's modules only for ros2)."""
    if platform not in ("world", "ros2"):
        _fail(f"--platform {platform!r}: use world or ros2")
    if platform == "world":
        if topics or twist_stamped or spawn or namespace != "/":
            _fail("the --ros-* options need --platform ros2")
        return None
    import importlib.util

    if importlib.util.find_spec("rosbags") is None:
        _fail("--platform ros2 needs the rosbags package: pip install 'btfleet[ros2]'")
    from .platforms.ros2 import Ros2Settings

    try:
        return Ros2Settings.parse(namespace, domain, topics, twist_stamped, spawn)
    except ValueError as exc:
        _fail(str(exc))


def run_robot(
    *,
    id_: str,
    tree: Path | None = None,
    cid_db: str | None = None,
    cid_arch: str = "default",
    capabilities: str = "",
    max_v: float = 0.5,
    max_w: float = 1.5,
    radius: float = 0.25,
    spawn: str | None = None,
    battery_pct: float | None = None,
    battery_wh: float | None = None,
    battery_health: float | None = None,
    retrain_min_rows: int = 20,
    retrain_epochs: int = 100,
    check_period: float = 10.0,
    queue_depth: int = 1,
    profile: str = "default",
    synthetic_battery: str = "words",
    check_speed: str = "cruise",
    continue_latch: bool = True,
    bid_gate: bool = True,
    award_hold: float = 0.5,
    stuck_s: float = 30.0,
    seed: int = 0,
    field_cache: str | None = None,
    platform: str = "world",
    ros_namespace: str = "/",
    ros_domain: int = 0,
    ros_topic: list[str] | None = None,
    ros_twist_stamped: bool = False,
    ros_spawn: bool = False,
    connect_timeout: float = 20.0,
    lease_ms: int | None = None,
    fleet: str = "default",
    connect: list[str] | None = None,
    listen: list[str] | None = None,
    mode: str | None = None,
    log_level: str = "INFO",
    log_json: bool = False,
) -> None:
    """Run a robot until SIGINT/SIGTERM (the options of ``btfleet robot``).

    Over 80 lines only by its signature, one keyword per option of the command line."""
    from protocol.datadir import robot_cid_db
    from protocol.keys import KeyGrammarError, check_name
    from protocol.logs import setup_logging
    from protocol.transport import TransportError, TransportSettings, check_certificate

    try:
        check_name("robot id", id_)
    except KeyGrammarError as exc:
        _fail(str(exc))
    _one_of("--cid-arch", cid_arch, ("default", "paper"))
    _one_of("--synthetic-battery", synthetic_battery, ("words", "formula"))
    _one_of("--check-speed", check_speed, ("cruise", "current"))
    try:
        cid_path = cid_db or str(robot_cid_db(fleet, id_))
    except KeyGrammarError as exc:
        _fail(f"--fleet: {exc}")
    caps, where = _capabilities(capabilities), _pose(spawn)
    ros2 = _ros2_settings(platform, ros_namespace, ros_domain, ros_topic, ros_twist_stamped, ros_spawn)
    try:  # before anything heavy starts: another identity's certificate is refused at once
        settings = TransportSettings.from_env(connect=connect, listen=listen, mode=mode, lease_ms=lease_ms)
        check_certificate(settings, "robot", id_)
        setup_logging(f"robot {id_}", log_level, log_json)
    except TransportError as exc:
        _fail(str(exc), exc.exit_code)
    except ValueError as exc:
        _fail(f"--log-level: {exc}")
    _check_tree(tree)  # nothing is created or sent before the tree builds: the CID file, a velocity command

    from .memory import limit_arenas

    limit_arenas()  # before Zenoh starts its threads

    from .agent import RobotConfig

    config = RobotConfig(
        fleet=fleet,
        id=id_,
        tree=tree,
        cid_db=cid_path,
        cid_arch=cid_arch,
        capabilities=caps,
        max_v=max_v,
        max_w=max_w,
        radius=radius,
        spawn=where,
        battery_capacity_wh=battery_wh,
        battery_health=battery_health,
        initial_battery_pct=battery_pct,
        retrain_min_rows=retrain_min_rows,
        retrain_epochs=retrain_epochs,
        check_period_s=check_period,
        queue_depth=queue_depth,
        profile=profile,
        synthetic_battery=synthetic_battery,
        check_speed=check_speed,
        continue_latch=continue_latch,
        bid_gate=bid_gate,
        award_hold_s=award_hold,
        stuck_s=stuck_s,
        seed=seed,
        field_cache=field_cache or None,
        connect_timeout_s=connect_timeout,
        platform=platform,
        ros2=ros2,
    )
    _serve(config, settings)


def _serve(config, settings) -> None:
    """Start the robot and run it until SIGINT/SIGTERM; a start that fails is one line and status 2."""
    import signal
    import threading

    from protocol.transport import TransportError

    from .agent import RobotAgent
    from .bt.errors import BTError
    from .platforms import PlatformError

    try:
        agent = RobotAgent(config, settings)
    except TransportError as exc:  # the router cannot be reached: the status every command gives
        _fail(str(exc), exc.exit_code)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        agent.start()
    except (PlatformError, BTError, ValueError, OSError) as exc:
        agent.close()
        _fail(f"robot {config.id} could not start: {exc}")
    print(f"robot {config.id} ready", flush=True)
    try:
        agent.run(stop)
    finally:
        agent.close()


def _one_of(option: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        _fail(f"{option} {value!r}: use {' or '.join(allowed)}")
