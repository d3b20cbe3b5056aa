"""A robot's profile (``--profile``, ``BTFLEET_PROFILE``) applied to its parsed options.

The knobs and their values per profile are ``protocol.profiles``; this module only knows which option
sets which knob, and that an option given explicitly wins over the profile's value. Which options were
given is asked of argparse itself (the knobs' defaults replaced by a marker, the same arguments parsed
again), so abbreviations and ``--opt=value`` count as given too.
"""

from __future__ import annotations

import argparse

from protocol import profiles

#: knob name -> the robot option's argparse dest.
DESTS = {
    "queue_depth": "queue_depth",
    "cid_arch": "cid_arch",
    "synthetic_battery": "synthetic_battery",
    "check_period_s": "check_period",
    "check_speed": "check_speed",
    "continue_latch": "continue_latch",
    "bid_gate": "bid_gate",
    "award_hold_s": "award_hold",
}
_UNSET = object()


def apply(ap: argparse.ArgumentParser, argv: list[str], args: argparse.Namespace) -> argparse.Namespace:
    """``args`` with every knob not given in ``argv`` set to its value in ``args.profile``."""
    try:
        wanted = profiles.values(args.profile, "robot")
    except ValueError as exc:
        ap.error(f"--profile: {exc}")
    if set(wanted) != set(DESTS):
        raise RuntimeError(f"robot knobs without an option: {sorted(set(wanted) ^ set(DESTS))}")
    ap.set_defaults(**{dest: _UNSET for dest in DESTS.values()})
    given = ap.parse_args(argv)
    for knob, dest in DESTS.items():
        if getattr(given, dest) is _UNSET:
            setattr(args, dest, wanted[knob])
    return args
