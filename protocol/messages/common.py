"""Shared field types and small value structs used by every message family.

Constrained aliases make msgspec reject NaN, infinities and absurd magnitudes
at decode time, so a receiver never sees them in fields that must be finite.
"""

from __future__ import annotations

from typing import Annotated

import msgspec

#: Major schema version. Within a major version, changes are additive only:
#: new fields always have defaults, so older payloads keep decoding.
SCHEMA_MAJOR = 1
#: Minor schema version, bumped for every additive change.
SCHEMA_MINOR = 2

#: Identifier of a robot, station, world or task: safe inside a Zenoh key.
Id = Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")]
#: Task, auction and round ids are built from the owner and a counter (``s1-0007``, ``s1-0007/r2``).
TaskId = Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}(/r[0-9]+)?$")]
#: A capability or requirement name, such as ``lift`` or ``gripper``.
Capability = Annotated[str, msgspec.Meta(pattern=r"^[a-z][a-z0-9_]{0,31}$")]
#: A finite real number (NaN and infinities are rejected).
Finite = Annotated[float, msgspec.Meta(ge=-1e12, le=1e12)]
#: A distance or coordinate in metres.
Metres = Annotated[float, msgspec.Meta(ge=-1e6, le=1e6)]
#: A non-negative distance in metres.
Distance = Annotated[float, msgspec.Meta(ge=0, le=1e9)]
#: Simulated time in seconds since the world started.
SimTime = Annotated[float, msgspec.Meta(ge=0, le=1e12)]
#: Battery state of charge in percent.
Percent = Annotated[float, msgspec.Meta(ge=0, le=100)]
#: A non-negative counter or sequence number.
Count = Annotated[int, msgspec.Meta(ge=0, le=2**62)]


class Message(msgspec.Struct, kw_only=True, forbid_unknown_fields=False):
    """Base of every message on the wire; ``version`` is the major schema version."""

    version: Annotated[int, msgspec.Meta(ge=1, le=1000)] = SCHEMA_MAJOR


def _parse(cls: type, text: str, names: tuple[str, ...], required: int, what: str, form: str):
    """``text`` as comma-separated numbers for ``names`` (the first ``required`` of them needed), checked
    against ``cls``'s field limits; a ValueError naming ``what`` otherwise."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if not required <= len(values) <= len(names):
        raise ValueError(f"{what} {text!r} is not {form}")
    try:
        return msgspec.convert(dict(zip(names, values, strict=False)), cls)
    except msgspec.ValidationError:
        raise ValueError(f"{what} {text}: coordinates must be finite, within ±1e6 m") from None


class Point(msgspec.Struct, kw_only=True):
    """A position on the map, in metres from the map origin."""

    x: Metres
    y: Metres

    @classmethod
    def parse(cls, text: str, what: str = "point") -> Point:
        """``"3.5,-2"`` -> Point, the one parser of every command line's X,Y; a ValueError naming ``what``."""
        return _parse(cls, text, ("x", "y"), 2, what, "X,Y in metres (e.g. 3.5,-2)")


class Pose(msgspec.Struct, kw_only=True):
    """A position in metres and a heading in radians (counter-clockwise from +x)."""

    x: Metres
    y: Metres
    theta: Annotated[float, msgspec.Meta(ge=-1e3, le=1e3)] = 0.0

    @classmethod
    def parse(cls, text: str, what: str = "pose") -> Pose:
        """``"3,4"`` or ``"3,4,1.57"`` -> Pose, the one parser of every command line's X,Y[,THETA]; a
        ValueError naming ``what``."""
        return _parse(cls, text, ("x", "y", "theta"), 2, what, "X,Y[,THETA] in metres/radians")


class Twist(msgspec.Struct, kw_only=True):
    """Linear (m/s) and angular (rad/s) velocity."""

    v: Finite = 0.0
    w: Finite = 0.0


class ErrorReply(Message, kw_only=True):
    """A queryable's answer when the request was refused; ``error`` says why."""

    error: str
    field: str = ""
