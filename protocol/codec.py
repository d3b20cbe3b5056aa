"""msgpack encoding and typed decoding of messages, with one precise error type.

A receiver that gets a bad payload catches ``ProtocolError``, logs it, counts it
and drops the message: it never dies on input.
"""

from __future__ import annotations

import json
import math
from typing import Any, TypeVar

import msgspec

from .messages import SCHEMA_MAJOR, Message
from .messages.common import validation_reason

M = TypeVar("M", bound=Message)

_encoder = msgspec.msgpack.Encoder()
_decoders: dict[type, msgspec.msgpack.Decoder] = {}


class ProtocolError(ValueError):
    """A payload that is not a valid message of the expected type.

    ``str()`` names the key, the message type and msgspec's reason, e.g.
    ``bad Bid on btfleet/f/robot/r1/bid/s1: Expected `int`, got `str` - at `$.round```.
    """

    def __init__(self, key: str, type_name: str, reason: str) -> None:
        self.key, self.type_name, self.reason = key, type_name, reason
        super().__init__(f"bad {type_name} on {key or '<no key>'}: {reason}")


def encode(msg: Message) -> bytes:
    """Encode one message as msgpack."""
    return _encoder.encode(msg)


def decode(data: bytes | bytearray | memoryview, type_: type[M], key: str = "") -> M:
    """Decode ``data`` as ``type_``; raise ``ProtocolError`` on any problem."""
    decoder = _decoders.get(type_)
    if decoder is None:
        decoder = _decoders[type_] = msgspec.msgpack.Decoder(type_)
    try:
        msg = decoder.decode(data)
    except msgspec.ValidationError as exc:
        raise ProtocolError(key, type_.__name__, _reason(exc, data)) from None
    except msgspec.DecodeError as exc:
        raise ProtocolError(key, type_.__name__, str(exc)) from None
    if msg.version != SCHEMA_MAJOR:
        raise ProtocolError(
            key,
            type_.__name__,
            f"schema major version {msg.version} is not supported (this build speaks {SCHEMA_MAJOR})",
        )
    return msg


def _reason(exc: msgspec.ValidationError, data) -> str:
    """Why a payload was refused; only then is it decoded again, untyped, to name a NaN as such."""
    try:
        return validation_reason(exc, msgspec.msgpack.decode(data))
    except msgspec.DecodeError:
        return str(exc)


def _finite_or_named(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, dict):
        return {k: _finite_or_named(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_named(v) for v in value]
    return value


def to_jsonable(msg: Any) -> Any:
    """Plain JSON-ready data; non-finite floats become "Infinity", "-Infinity" or "NaN".

    msgpack carries IEEE floats, so an infinite BID needs no such care on the wire.
    """
    return _finite_or_named(msgspec.to_builtins(msg))


def to_json(msg: Any) -> str:
    """One line of JSON for exports and logs, with the same infinity encoding."""
    return json.dumps(to_jsonable(msg), separators=(",", ":"), allow_nan=False)
