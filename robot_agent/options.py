"""The options of a robot process (``btfleet robot`` and ``python -m robot_agent``), in one table.

The robot has one command line, parsed with argparse so that a robot process never imports typer or
click (about 12 MB of resident memory each). ``btfleet robot`` hands its arguments here unchanged.
Defaults come from ``RobotConfig``, and ``--profile``'s values for the knobs not given
(``robot_agent.profiles``); a bad value exits with status 2 and a one-line message naming the option, as
every other ``btfleet`` command does.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from robot_agent.config import RobotConfig

_D = RobotConfig(fleet="default", id="")


def _ranged(kind, lo=None, hi=None, flag=""):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a valid {kind.__name__}") from None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            if lo is not None and hi is not None:
                bounds = f"in the range {lo}..{hi}"
            else:
                bounds = f"at least {lo}" if lo is not None else f"at most {hi}"
            raise argparse.ArgumentTypeError(f"{flag} {value} is not {bounds}")
        return value

    return parse


#: (flags, dest, type or "bool"/"list", default, help, (min, max), environment variable)
OPTIONS: list[tuple] = [
    ("--id", "id_", str, None, "Robot id, e.g. r1.", None, None),
    ("--tree", "tree", Path, None, "BehaviorTree.CPP v4 XML (default: the shipped tree).", None, None),
    ("--cid-db", "cid_db", str, None,
     "CID SQLite file (default: robot-<id>.cid.db in the fleet's data directory, see README).", None, None),
    ("--profile", "profile", str, _D.profile,
     "default (btfleet) or seed (chapter 3 as written): the knobs' values unless given (docs/profiles.md).", None,
     "BTFLEET_PROFILE"),
    ("--cid-arch", "cid_arch", str, _D.cid_arch, "CID network: default or paper (4-20-20-2 linear).", None, None),
    ("--synthetic-battery", "synthetic_battery", str, _D.synthetic_battery,
     "Initial weights' battery rule: words (dB = 5 x dT) or formula (dB = dT x 0.05).", None, None),
    ("--capabilities", "capabilities", str, "", "Comma-separated capabilities, e.g. lift,handover.", None, None),
    ("--max-v", "max_v", float, _D.max_v, "Top speed, m/s.", (0.01, 10), None),
    ("--max-w", "max_w", float, _D.max_w, "Top turn rate, rad/s.", (0.01, 20), None),
    ("--radius", "radius", float, _D.radius, "Body radius, m.", (0.01, 5), None),
    ("--spawn", "spawn", str, None, "Where to appear: X,Y[,THETA] (default: the world picks).", None, None),
    ("--battery-pct", "battery_pct", float, None, "Initial charge, % (scenarios).", (0, 100), None),
    ("--battery-wh", "battery_wh", float, None, "Battery capacity, Wh (scenarios).", (0.001, None), None),
    ("--battery-health", "battery_health", float, None, "Usable share of the capacity.", (0.01, 1), None),
    ("--retrain-min-rows", "retrain_min_rows", int, _D.retrain_min_rows, "Fewest CID rows worth a retraining.",
     (1, None), None),
    ("--retrain-epochs", "retrain_epochs", int, _D.retrain_epochs, "Most epochs per retraining.", (1, None), None),
    ("--check-period", "check_period", float, _D.check_period_s, "Longest a CanContinue/CanReturn is kept, sim s.",
     (0, None), None),
    ("--check-speed", "check_speed", str, _D.check_speed,
     "CanContinue/CanReturn's speed: cruise (smoothed) or current (this tick's).", None, None),
    ("--continue-latch", "continue_latch", "bool", _D.continue_latch, "A failed CanContinue stays false for the task.",
     None, None),
    ("--bid-gate", "bid_gate", "bool", _D.bid_gate, "Bid CANNOT where CanContinue would fail at the start.", None,
     None),
    ("--award-hold", "award_hold", float, _D.award_hold_s, "Hold an award back while a better round is open, sim s.",
     (0, 60), None),
    ("--queue-depth", "queue_depth", int, _D.queue_depth, "Tasks to queue after the one under way (0 or 1).",
     (0, 1), None),
    ("--stuck-after", "stuck_s", float, _D.stuck_s, "No 0.5 m of progress for this long: call help.", (1, None),
     None),
    ("--seed", "seed", int, _D.seed, "Random seed of the robot's random choices (CID training).", None, None),
    ("--field-cache", "field_cache", str, None,
     "Directory the robots of a run share planning distance fields through (btfleet run sets one).", None,
     "BTFLEET_FIELD_CACHE"),
    ("--platform", "platform", str, _D.platform, "What to drive: world (btfleet's world) or ros2 (docs/ros2.md).",
     None, None),
    ("--ros-namespace", "ros_namespace", str, "/", "ros2: the namespace of the robot's topics, e.g. /tb1.", None, None),
    ("--ros-domain", "ros_domain", int, 0, "ros2: the ROS domain id.", (0, 232), "ROS_DOMAIN_ID"),
    ("--ros-topic", "ros_topic", "list", None,
     "ros2: FEATURE=NAME (repeatable), FEATURE one of cmd_vel, odom, scan, battery_state, map, amcl_pose.", None, None),
    ("--ros-twist-stamped", "ros_twist_stamped", "bool", False, "ros2: cmd_vel as TwistStamped (Nav2 on Jazzy).",
     None, None),
    ("--ros-spawn", "ros_spawn", "bool", False, "ros2: first ask btfleet's world for a simulated body (btfleet run).",
     None, None),
    ("--connect-timeout", "connect_timeout", float, _D.connect_timeout_s,
     "Wall seconds to wait at start-up for the map, the world and the platform's first data.", (0.1, 3600), None),
    ("--lease-ms", "lease_ms", int, None, "Zenoh transport lease (ms).", None, None),
    ("--fleet", "fleet", str, "default", "Fleet namespace: keys live under btfleet/<fleet>/.", None, "BTFLEET_FLEET"),
    ("--connect", "connect", "list", None,
     "Zenoh endpoint to connect to (repeatable); default tcp/127.0.0.1:7447.", None, None),
    ("--listen", "listen", "list", None, "Zenoh endpoint to listen on (repeatable).", None, None),
    ("--mode", "mode", str, None, "Zenoh mode: client (default), peer or router.", None, None),
    ("--log-level", "log_level", str, "INFO", "DEBUG, INFO, WARNING or ERROR.", None, "BTFLEET_LOG_LEVEL"),
    ("--log-json", "log_json", "bool", False, "Log one JSON object per line.", None, None),
]  # fmt: skip


def parser(env: dict[str, str] | None = None) -> argparse.ArgumentParser:
    """The robot's argument parser; environment variables give the defaults they name."""
    env = os.environ if env is None else env
    ap = argparse.ArgumentParser(
        prog="btfleet robot",
        description="Run a robot: its behavior tree, CID bids, task execution, transfers, help calls and recharging.",
    )
    for flag, dest, kind, default, text, bounds, envvar in OPTIONS:
        if envvar and env.get(envvar):
            default = env[envvar]
        kw: dict = {"dest": dest, "help": text.replace("%", "%%"), "default": default}
        if dest == "id_":
            kw["required"] = True
        if kind == "bool":
            ap.add_argument(flag, action=argparse.BooleanOptionalAction, **kw)
            continue
        kw["metavar"] = flag[2:].upper().replace("-", "_")
        if kind == "list":
            ap.add_argument(flag, action="append", type=str, **kw)
        elif kind in (int, float):
            lo, hi = bounds or (None, None)
            ap.add_argument(flag, type=_ranged(kind, lo, hi, flag), **kw)
        else:
            if kind is Path and default is not None:
                kw["default"] = Path(default)
            ap.add_argument(flag, type=kind, **kw)
    return ap


_TAKES_VALUE = {flag for flag, _, kind, *_ in OPTIONS if kind != "bool"}


def parse(argv: list[str], env: dict[str, str] | None = None) -> argparse.Namespace:
    """Parse a robot's arguments. ``--spawn -3.5,2`` is a value, though argparse would take it for a flag."""
    joined: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in _TAKES_VALUE and i + 1 < len(argv) and argv[i + 1].startswith("-") and argv[i + 1][1:2].isdigit():
            joined.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
            continue
        joined.append(argv[i])
        i += 1
    ap = parser(env)
    from robot_agent.profiles import apply

    return apply(ap, joined, ap.parse_args(joined))
