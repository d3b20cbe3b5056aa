"""Hypothesis-generated bad payloads for one message type: each one must fail ``protocol.codec.decode``.

Four classes, as the fuzzing brief names them:

- ``random_bytes``: arbitrary bytes;
- ``wrong_type``: valid msgpack that is not the expected message (another message, a scalar, a list, a map
  of junk);
- ``truncated``: a valid message cut short;
- ``out_of_range``: a valid message with one value replaced by NaN, infinity, a negative battery, a huge
  array, an unknown enum value, an absurd id, a wrong version or a missing field.

Every payload is checked locally: it is kept only if the codec refuses it, so a receiver that accepts it
has a bug. ``impostors`` builds the other kind of bad input, a valid message whose id names someone other
than the key's speaker.
"""

from __future__ import annotations

import math
import random
from typing import Any

import msgspec
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hseed
from hypothesis import strategies as st

from protocol.codec import ProtocolError, decode, encode
from protocol.messages import MESSAGES
from tests.strategies import _enum_value, strategy_for

CLASSES = ("random_bytes", "wrong_type", "truncated", "out_of_range")

#: Values that no constrained field accepts everywhere; one of them replaces one value of a valid message.
HUGE_ARRAY = [0.0] * 20_000
ABSURD = [
    math.nan,
    math.inf,
    -math.inf,
    -1,
    -1.0,
    -50.0,  # a negative battery
    1e308,
    -1e308,
    2**64 - 1,
    -(2**63),
    "not-a-known-enum-value",
    "x" * 300,  # an absurd id: too long for the id pattern
    "../../etc/passwd",
    "robot/*/bid",  # key syntax inside an id
    "",
    None,
    True,
    b"\xff\x00",
    {},
    [],
    HUGE_ARRAY,
    [[1, 2, 3]] * 5000,
]


def _builtins(msg: Any) -> Any:
    return msgspec.to_builtins(msg, builtin_types=(bytes,), enc_hook=_enum_value)


def _paths(value: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path to a value inside nested dicts and lists (the root excluded)."""
    out = []
    if isinstance(value, dict):
        for k, v in value.items():
            out.append((*prefix, k))
            out.extend(_paths(v, (*prefix, k)))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.append((*prefix, i))
            out.extend(_paths(v, (*prefix, i)))
    return out


def _replace(value: Any, path: tuple, new: Any, delete: bool = False) -> Any:
    if not path:
        return new
    head, rest = path[0], path[1:]
    if isinstance(value, dict):
        value = dict(value)
        if delete and not rest:
            value.pop(head, None)
        else:
            value[head] = _replace(value[head], rest, new, delete)
        return value
    value = list(value)
    if delete and not rest:
        del value[head]
    else:
        value[head] = _replace(value[head], rest, new, delete)
    return value


def mutate(data: dict, rng: random.Random) -> Any:
    """One out-of-range mutation of a message's builtins."""
    paths = _paths(data)
    choice = rng.random()
    if choice < 0.1:
        return {**data, "version": rng.choice([0, 2, 999, -1, "1"])}
    if choice < 0.2 and paths:
        return _replace(data, rng.choice(paths), None, delete=True)  # a missing (maybe required) field
    if not paths:
        return {**data, "version": 2}
    return _replace(data, rng.choice(paths), rng.choice(ABSURD))


_junk = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**64 - 1)
    | st.floats()
    | st.text(max_size=8)
    | st.binary(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)
_pool: list[bytes] = []


def _examples(strategy: st.SearchStrategy, n: int, seed: int) -> list[Any]:
    """``n`` values drawn by hypothesis (fewer when it runs dry), reproducibly."""
    out: list[Any] = []

    @hseed(seed)
    @settings(
        max_examples=n, database=None, phases=[Phase.generate], suppress_health_check=list(HealthCheck), deadline=None
    )
    @given(strategy)
    def collect(value: Any) -> None:
        out.append(value)

    collect()
    return out[:n]


def wrong_type_pool() -> list[bytes]:
    """Valid msgpack that is no particular message: every other message type, and junk (built once)."""
    if not _pool:
        for i, m in enumerate(MESSAGES):
            _pool.extend(encode(x) for x in _examples(strategy_for(m), 6, i))
        _pool.extend(msgspec.msgpack.encode(x) for x in _examples(_junk, 60, 99))
    return _pool


def _one(cls: str, type_: type, bases: list[Any], rng: random.Random) -> bytes:
    if cls == "random_bytes":
        return rng.randbytes(rng.choice([0, 1, 2, 8, 32, 128, 512]))
    if cls == "wrong_type":
        return rng.choice(wrong_type_pool())
    base = rng.choice(bases)
    if cls == "truncated":
        data = encode(base)
        return data[: rng.randrange(len(data))]
    return msgspec.msgpack.encode(mutate(_builtins(base), rng))


def refused(payload: bytes, type_: type) -> bool:
    try:
        decode(payload, type_)
    except ProtocolError:
        return True
    return False


def bad_payloads(type_: type, n: int, seed: int = 0) -> list[tuple[str, bytes]]:
    """``n`` distinct bad payloads for ``type_``, reproducibly from ``seed``.

    Hypothesis draws the valid messages that truncation and mutation start from (the structured part);
    a seeded RNG picks the class and the cut or the mutation, so thousands of inputs cost little.
    """
    bases = valid_messages(type_, max(8, min(n // 10, 200)), seed)
    rng = random.Random(f"{type_.__name__}/{seed}")
    out: list[tuple[str, bytes]] = []
    seen: set[bytes] = set()
    tries = 0
    while len(out) < n and tries < n * 50:
        tries += 1
        cls = CLASSES[tries % len(CLASSES)]
        payload = _one(cls, type_, bases, rng)
        if payload not in seen and refused(payload, type_):
            seen.add(payload)
            out.append((cls, payload))
    return out


def valid_messages(type_: type, n: int, seed: int = 0) -> list[Any]:
    """``n`` valid instances of ``type_`` (hypothesis), for impostors."""
    return _examples(strategy_for(type_), n, seed)


def impostors(type_: type, field: str, speaker: str, n: int, seed: int = 0) -> list[tuple[str, bytes]]:
    """Valid messages whose ``field`` (the sender's id) names someone other than ``speaker``."""
    out = []
    for msg in valid_messages(type_, n, seed):
        if getattr(msg, field) in (speaker, None):  # no claim, or a true one
            continue
        out.append(("impostor", encode(msg)))
    return out
