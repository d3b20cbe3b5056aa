"""Shared field types and small value structs used by every message family.

Constrained aliases make msgspec reject NaN, infinities and absurd magnitudes
at decode time, so a receiver never sees them in fields that must be finite.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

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
#: The limit of every coordinate, in metres either side of the map origin.
COORDINATE_LIMIT_M = 1e6
#: A distance or coordinate in metres.
Metres = Annotated[float, msgspec.Meta(ge=-COORDINATE_LIMIT_M, le=COORDINATE_LIMIT_M)]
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


def not_finite(value: float) -> str:
    """How a non-finite number reads in an error: ``NaN``, ``inf`` or ``-inf``."""
    return "NaN" if math.isnan(value) else ("inf" if value > 0 else "-inf")


def _parse(cls: type, text: str, names: tuple[str, ...], required: int, what: str, form: str):
    """``text`` as comma-separated numbers for ``names`` (the first ``required`` of them needed), checked
    against ``cls``'s field limits; a ValueError naming ``what`` otherwise."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if not required <= len(values) <= len(names):
        raise ValueError(f"{what} {text!r} is not {form}")
    bad = next((v for v in values if not math.isfinite(v)), None)
    if bad is not None:
        raise ValueError(f"{what} {text}: {not_finite(bad)} is not a coordinate")
    try:
        return msgspec.convert(dict(zip(names, values, strict=False)), cls)
    except msgspec.ValidationError:
        heading = ", the heading within ±1000 rad" if "theta" in names else ""
        raise ValueError(f"{what} {text}: coordinates must lie within ±{COORDINATE_LIMIT_M:,.0f} m{heading}") from None


_AT = re.compile(r" - at `\$((?:\.\w+|\[\d+\])*)`$")
_STEP = re.compile(r"\.(\w+)|\[(\d+)\]")


def validation_reason(exc: msgspec.ValidationError, data: Any) -> str:
    """msgspec's reason for refusing ``data``, except that a NaN or infinite number reads ``NaN is not a
    coordinate - at `$.start.x``` (or ``... is not a number`` outside a coordinate) instead of msgspec's
    ``Expected `float` >= -1000000.0``. ``data`` is what was decoded or converted: builtins or a Struct."""
    text = str(exc)
    at = _AT.search(text)
    if at is None or not text.startswith("Expected `float`"):
        return text
    value, steps = data, _STEP.findall(at.group(1))
    try:
        for name, index in steps:
            value = value[int(index)] if index else (value[name] if isinstance(value, dict) else getattr(value, name))
    except (LookupError, AttributeError, TypeError):
        return text
    if not isinstance(value, float) or math.isfinite(value):
        return text
    # NaN and -inf fail a coordinate's lower limit; +inf its upper one, which other fields may share.
    limit = f"{COORDINATE_LIMIT_M:.1f}"
    coordinate = f">= -{limit}" in text or (f"<= {limit}" in text and steps and steps[-1][0] in ("", "x", "y"))
    return f"{not_finite(value)} is not a {'coordinate' if coordinate else 'number'}{text[at.start() :]}"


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
