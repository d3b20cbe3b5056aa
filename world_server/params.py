"""Every tunable of the world, with its default, overridable per map or scenario file.

A native TOML map (or a scenario that uses a ROS map as ``base``) may carry the tables ``[world]``,
``[battery]`` and ``[sensors]``; each key there replaces the default of the same name below. Unknown
keys and values of the wrong type or sign are refused with a message naming the table and key.
docs/world.md lists them with their meaning.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any


class ParamError(ValueError):
    """A parameter table entry that cannot be used; the text names the table and the key."""


@dataclass
class WorldParams:
    #: Simulated seconds per world step (one Clock tick, one control period).
    dt: float = 0.05
    #: Physics sub-steps per world step; the control body is re-aimed before each.
    substeps: int = 2
    #: A robot whose last command is older than this (simulated seconds) brakes to a stop.
    cmd_timeout: float = 0.5
    #: RobotState (with its scan) is published every this many simulated seconds; 0 = every step.
    state_period: float = 0.0
    #: WorldSnapshot period in simulated seconds.
    snapshot_period: float = 0.5
    #: A robot within this distance of a dock point and nearly still is docked (and charges).
    dock_radius: float = 0.3
    #: "Nearly still": speed below this (m/s) and turn rate below 4x this (rad/s).
    dock_max_speed: float = 0.05
    #: Motor force bound per kg of robot (m/s^2): how hard the control body may pull the body.
    motor_accel: float = 20.0
    #: Motor torque bound per unit of moment of inertia (rad/s^2).
    motor_alpha: float = 40.0
    #: Allowed overlap between shapes (m); pymunk's default of 0.1 would allow 10 cm.
    collision_slop: float = 0.002
    friction: float = 0.5
    #: Wall seconds a lockstep participant may be silent before the world stops waiting for it.
    lockstep_timeout: float = 10.0
    #: Dock layout of stations given as a dock count: distance in front of the station and spacing.
    dock_offset: float = 1.5
    dock_spacing: float = 1.2


@dataclass
class BatteryParams:
    #: Nominal capacity in watt-hours (a robot's registration may override it).
    capacity_wh: float = 20.0
    #: State of health in (0, 1]: usable capacity = capacity_wh * health.
    health: float = 1.0
    #: State of charge at registration, percent.
    initial_pct: float = 100.0
    #: Constant draw of computer, sensors and radio, watts.
    device_power_w: float = 8.0
    #: Rolling resistance coefficient mu in mu*m*g*v (includes drivetrain drag).
    friction_mu: float = 0.1
    #: Drivetrain efficiency: electrical power = mechanical power / efficiency.
    efficiency: float = 0.8
    gravity: float = 9.81
    #: Wheel track as a multiple of the robot radius (for turning-in-place friction).
    track_ratio: float = 1.6
    #: Non-linear discharge: drain multiplier k(s) = 1 + sag_linear*(1-s) + sag_low*exp(-s/sag_knee).
    sag_linear: float = 0.15
    sag_low: float = 0.5
    sag_knee: float = 0.1
    #: Constant-current charge rate in C (1 C fills the nominal capacity in one hour).
    charge_c_rate: float = 2.0
    #: State of charge (0..1) where constant current ends and constant voltage tapers.
    cv_start: float = 0.8
    #: Smallest taper rate as a fraction of the CC rate, so charging ends in finite time.
    taper_floor: float = 0.03


@dataclass
class SensorParams:
    #: Rays of the range scan, spread evenly over ``fov`` radians starting at -fov/2.
    rays: int = 32
    fov: float = 2 * math.pi
    range_max: float = 5.0


@dataclass
class ObstacleParams:
    """Defaults of a dynamic-obstacle zone; each ``[[zones]]`` entry may override them."""

    count: int = 0
    speed: float = 0.5
    radius: float = 0.3
    mass: float = 60.0
    #: Seconds an obstacle stands still on reaching its goal.
    pause_s: float = 1.0


SECTIONS: dict[str, type] = {"world": WorldParams, "battery": BatteryParams, "sensors": SensorParams}
#: Keys that may be zero; every other number must be positive.
_MAY_BE_ZERO = {"state_period", "count", "pause_s", "sag_linear", "sag_low", "initial_pct", "taper_floor"}
_AT_MOST_ONE = {"health", "efficiency", "cv_start", "taper_floor"}


@dataclass
class Params:
    world: WorldParams = field(default_factory=WorldParams)
    battery: BatteryParams = field(default_factory=BatteryParams)
    sensors: SensorParams = field(default_factory=SensorParams)


def build(cls: type, table: dict[str, Any] | None, where: str) -> Any:
    """An instance of the dataclass ``cls`` with ``table``'s values over the defaults, each one checked."""
    table = dict(table or {})
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ParamError(f"[{where}]: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(names))})")
    out = cls()
    for key, value in table.items():
        default = getattr(out, key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParamError(f"[{where}] {key} = {value!r}: expected a number")
        if isinstance(default, int) and not isinstance(value, int):
            raise ParamError(f"[{where}] {key} = {value!r}: expected an integer")
        if not math.isfinite(value) or value < 0 or (value == 0 and key not in _MAY_BE_ZERO):
            raise ParamError(f"[{where}] {key} = {value!r}: must be {'>= 0' if key in _MAY_BE_ZERO else '> 0'}")
        if key in _AT_MOST_ONE and value > 1:
            raise ParamError(f"[{where}] {key} = {value!r}: must be at most 1")
        if key == "initial_pct" and value > 100:
            raise ParamError(f"[{where}] {key} = {value!r}: must be at most 100")
        setattr(out, key, type(default)(value))
    return out


def from_tables(tables: dict[str, dict[str, Any]]) -> Params:
    """``Params`` from the ``[world]``, ``[battery]`` and ``[sensors]`` tables of a map or scenario."""
    return Params(**{name: build(cls, tables.get(name), name) for name, cls in SECTIONS.items()})
