"""Test data built from the messages' own type information (``msgspec.inspect``).

``strategy_for(T)`` is a hypothesis strategy of valid ``T`` values that honours
every constraint the schema states; ``minimal(T)`` is one deterministic valid
value with only the required fields set, the payload an older producer writes.
"""

from __future__ import annotations

import enum
import math
from typing import Any

import msgspec
import msgspec.inspect as mi
from hypothesis import strategies as st

from protocol.messages import SCHEMA_MAJOR, Bid, BidKind, Pose

# Deterministic examples for the constrained string patterns of protocol.messages.common.
PATTERN_EXAMPLES = {
    r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$": "r1",
    r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}(/r[0-9]+)?$": "s1-0001",
    r"^[a-z][a-z0-9_]{0,31}$": "lift",
}


def _bounds(t: Any) -> tuple[Any, Any]:
    lo = t.ge if t.ge is not None else t.gt
    hi = t.le if t.le is not None else t.lt
    return lo, hi


def _strategy(t: mi.Type) -> st.SearchStrategy:
    if isinstance(t, mi.StructType):
        fields = {f.name: st.just(SCHEMA_MAJOR) if f.name == "version" else _strategy(f.type) for f in t.fields}
        return st.fixed_dictionaries(fields).map(lambda kw, cls=t.cls: cls(**kw))
    if isinstance(t, mi.BoolType):
        return st.booleans()
    if isinstance(t, mi.IntType):
        lo, hi = _bounds(t)
        lo = lo + 1 if t.gt is not None else lo
        hi = hi - 1 if t.lt is not None else hi
        return st.integers(lo if lo is not None else -(2**40), hi if hi is not None else 2**40)
    if isinstance(t, mi.FloatType):
        lo, hi = _bounds(t)
        return st.floats(
            min_value=lo,
            max_value=hi,
            exclude_min=t.gt is not None,
            exclude_max=t.lt is not None,
            allow_nan=False,
            allow_infinity=lo is None or hi is None,
        )
    if isinstance(t, mi.StrType):
        if t.pattern:
            return st.from_regex(t.pattern, fullmatch=True)
        return st.text(max_size=t.max_length or 24)
    if isinstance(t, mi.BytesType):
        return st.binary(max_size=min(t.max_length or 64, 64))
    if isinstance(t, mi.NoneType):
        return st.none()
    if isinstance(t, mi.EnumType):
        return st.sampled_from(list(t.cls))
    if isinstance(t, mi.LiteralType):
        return st.sampled_from(t.values)
    if isinstance(t, mi.ListType):
        return st.lists(_strategy(t.item_type), max_size=min(t.max_length or 4, 4))
    if isinstance(t, mi.VarTupleType):
        return st.lists(_strategy(t.item_type), max_size=4).map(tuple)
    if isinstance(t, mi.TupleType):
        return st.tuples(*[_strategy(i) for i in t.item_types])
    if isinstance(t, mi.DictType):
        return st.dictionaries(_strategy(t.key_type), _strategy(t.value_type), max_size=3)
    if isinstance(t, mi.UnionType):
        return st.one_of(*[_strategy(i) for i in t.types])
    raise NotImplementedError(f"no strategy for {t!r}")


def strategy_for(cls: type) -> st.SearchStrategy:
    return _strategy(mi.type_info(cls))


def _minimal(t: mi.Type) -> Any:
    if isinstance(t, mi.StructType):
        return t.cls(**{f.name: _minimal(f.type) for f in t.fields if f.required})
    if isinstance(t, mi.BoolType):
        return True
    if isinstance(t, mi.IntType | mi.FloatType):
        lo, hi = _bounds(t)
        value = lo if lo is not None else 0
        if t.gt is not None:
            value = lo + (1 if isinstance(t, mi.IntType) else 0.5)
        if hi is not None and not math.isinf(hi):
            value = min(value, hi)
        return float(value) if isinstance(t, mi.FloatType) else int(value)
    if isinstance(t, mi.StrType):
        return PATTERN_EXAMPLES.get(t.pattern, "x") if t.pattern else "x"
    if isinstance(t, mi.BytesType):
        return b"\x00\x64"
    if isinstance(t, mi.NoneType):
        return None
    if isinstance(t, mi.EnumType):
        return next(iter(t.cls))
    if isinstance(t, mi.ListType | mi.VarTupleType | mi.DictType):
        return [] if not isinstance(t, mi.DictType) else {}
    if isinstance(t, mi.TupleType):
        return tuple(_minimal(i) for i in t.item_types)
    if isinstance(t, mi.UnionType):
        return _minimal(t.types[0])
    raise NotImplementedError(f"no minimal value for {t!r}")


def minimal(cls: type) -> Any:
    """One deterministic valid instance of ``cls`` with only its required fields set."""
    return _minimal(mi.type_info(cls))


def required_only_payload(cls: type) -> bytes:
    """msgpack of ``minimal(cls)`` with every defaulted field left out, as an older producer sends it."""
    info = mi.type_info(cls)
    value = minimal(cls)
    payload = {
        f.encode_name: msgspec.to_builtins(getattr(value, f.name), builtin_types=(bytes,), enc_hook=_enum_value)
        for f in info.fields
        if f.required
    }
    return msgspec.msgpack.encode(payload)


def _enum_value(obj: Any) -> Any:
    if isinstance(obj, enum.Enum):
        return obj.value
    raise TypeError(type(obj))


def cannot_bid(auction_id: str = "s1-0001", round_: int = 0, battery_pct: float = 3) -> Bid:
    """r1's "cannot" bid: its value is +inf (an IEEE float on the wire, the string "Infinity" in JSON)."""
    return Bid(auction_id=auction_id, round=round_, robot="r1", kind=BidKind.CANNOT, value=math.inf,
               pose=Pose(x=1, y=2), battery_pct=battery_pct)  # fmt: skip
