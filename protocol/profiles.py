"""Profiles (design note 8): the settings where btfleet departs from the dissertation's chapter 3, by name.

Every departure is one named setting (a ``Knob``) with one definition, here. A profile is a named set of
their values: ``default`` is btfleet's behaviour, ``seed`` chapter 3 as written. A process takes its
profile from ``--profile`` or ``BTFLEET_PROFILE``; an option given explicitly wins over its profile's
value. docs/profiles.md gives each knob's reading of the text and its measured effect.
"""

from __future__ import annotations

from dataclasses import dataclass

PROFILES = ("default", "seed")
#: The environment variable ``btfleet run`` and fleet files hand a profile to their children with.
ENV = "BTFLEET_PROFILE"


@dataclass(frozen=True)
class Knob:
    """One setting: which process reads it, its value in each profile, the option that sets it."""

    name: str
    side: str  # "robot" or "station"
    default: object
    seed: object
    option: str
    meaning: str


KNOBS: tuple[Knob, ...] = (
    Knob("queue_depth", "robot", 1, 0, "--queue-depth", "tasks a committed robot bids for after its current one"),
    Knob("cid_arch", "robot", "default", "paper", "--cid-arch", "CID network: 4-32-32-2 tanh or 4-20-20-2 linear"),
    Knob("synthetic_battery", "robot", "words", "formula", "--synthetic-battery",
         "initial weights' battery rule: dB = 5 x dT (words) or dB = dT x 0.05 (formula)"),
    Knob("check_period_s", "robot", 10.0, 0.0, "--check-period",
         "longest a CanContinue/CanReturn answer is kept (0: every tick)"),
    Knob("check_speed", "robot", "cruise", "current", "--check-speed",
         "CanContinue/CanReturn's V: the smoothed cruising speed or the current reading"),
    Knob("continue_latch", "robot", True, False, "--continue-latch",
         "a CanContinue that failed stays false for that task"),
    Knob("bid_gate", "robot", True, False, "--bid-gate",
         "a free robot bids CANNOT where CanContinue would fail at the start, or for a task it gave up"),
    Knob("award_hold_s", "robot", 0.5, 0.0, "--award-hold",
         "how long a free robot holds an award back while a round it bid better for is open"),
    Knob("joint", "station", True, False, "--joint", "rounds closing in the same step are awarded jointly"),
    Knob("robot_capacity", "station", 2, 1, "--robot-capacity", "tasks a station lets one robot hold"),
)  # fmt: skip
_BY_NAME = {k.name: k for k in KNOBS}


def check(profile: str) -> str:
    """``profile`` if it is one, else a ``ValueError`` naming the choices."""
    if profile not in PROFILES:
        raise ValueError(f"profile {profile!r}: use {' or '.join(PROFILES)}")
    return profile


def values(profile: str, side: str) -> dict[str, object]:
    """Knob name -> value in ``profile``, for the knobs ``side`` (robot, station) reads."""
    check(profile)
    return {k.name: getattr(k, profile) for k in KNOBS if k.side == side}


def default(name: str) -> object:
    """The default profile's value of knob ``name`` (the dataclasses' defaults read it here)."""
    return _BY_NAME[name].default
