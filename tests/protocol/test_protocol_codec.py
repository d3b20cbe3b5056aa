"""Round trips for every message, and precise errors for garbage, wrong types and wrong versions."""

from __future__ import annotations

import math

import msgspec
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from protocol import MESSAGES, ProtocolError, decode, encode, to_json, to_jsonable
from protocol.messages import Bid, RobotState
from tests.strategies import cannot_bid, minimal, required_only_payload, strategy_for

KEY = "btfleet/t/robot/r1/bid/s1"


@pytest.mark.parametrize("msg_type", MESSAGES, ids=lambda m: m.__name__)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_round_trip(msg_type, data):
    msg = data.draw(strategy_for(msg_type))
    assert decode(encode(msg), msg_type) == msg


@pytest.mark.parametrize("msg_type", MESSAGES, ids=lambda m: m.__name__)
@settings(max_examples=25, deadline=None)
@given(garbage=st.binary(max_size=64))
def test_garbage_bytes_raise_protocol_error(msg_type, garbage):
    try:
        decode(garbage, msg_type, KEY)
    except ProtocolError as exc:
        assert exc.key == KEY and exc.type_name == msg_type.__name__ and exc.reason
    # Some short byte strings are valid payloads by chance; those must decode to the type.


def test_wrong_type_error_names_key_type_and_field():
    payload = msgspec.msgpack.encode(
        {
            "auction_id": "s1-0001",
            "round": "two",
            "robot": "r1",
            "value": 1.0,
            "pose": {"x": 0, "y": 0},
            "battery_pct": 5,
        }
    )
    with pytest.raises(ProtocolError) as err:
        decode(payload, Bid, KEY)
    text = str(err.value)
    assert KEY in text and "Bid" in text and "Expected `int`, got `str`" in text and "$.round" in text


def test_missing_required_field_is_named():
    with pytest.raises(ProtocolError, match=r"missing required field `battery_pct`"):
        decode(
            msgspec.msgpack.encode(
                {"auction_id": "a", "round": 0, "robot": "r1", "value": 1.0, "pose": {"x": 0, "y": 0}}
            ),
            Bid,
        )


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0, 101.0])
def test_out_of_range_battery_rejected(bad):
    msg = msgspec.to_builtins(minimal(RobotState))
    msg["battery_pct"] = bad
    with pytest.raises(ProtocolError, match=r"\$\.battery_pct"):
        decode(msgspec.msgpack.encode(msg), RobotState)


def test_unknown_enum_value_rejected():
    msg = msgspec.to_builtins(minimal(Bid))
    msg["kind"] = "maybe"
    with pytest.raises(ProtocolError, match=r"Invalid enum value 'maybe' - at `\$\.kind`"):
        decode(msgspec.msgpack.encode(msg), Bid)


def test_infinite_bid_survives_the_wire_and_json():
    bid = cannot_bid()
    assert decode(encode(bid), Bid).value == math.inf
    assert to_jsonable(bid)["value"] == "Infinity"
    assert '"value":"Infinity"' in to_json(bid)


def test_newer_major_version_is_refused_with_reason():
    msg = msgspec.to_builtins(minimal(Bid))
    msg["version"] = 2
    with pytest.raises(ProtocolError, match="schema major version 2 is not supported"):
        decode(msgspec.msgpack.encode(msg), Bid)


def test_unknown_fields_from_a_newer_minor_version_are_ignored():
    msg = msgspec.to_builtins(minimal(Bid))
    msg["added_in_1_7"] = {"anything": [1, 2]}
    assert decode(msgspec.msgpack.encode(msg), Bid) == minimal(Bid)


@pytest.mark.parametrize("msg_type", MESSAGES, ids=lambda m: m.__name__)
def test_required_only_payload_decodes(msg_type):
    """A producer that knows only the required fields (an older minor version) is still understood."""
    assert decode(required_only_payload(msg_type), msg_type) == minimal(msg_type)
