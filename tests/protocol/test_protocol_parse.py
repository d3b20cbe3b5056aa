"""``Pose.parse`` and ``Point.parse``: the one X,Y[,THETA] parser of every command line."""

from __future__ import annotations

import math

import pytest

from protocol.messages import Point, Pose


def test_pose_and_point_parse_what_command_lines_write():
    assert Pose.parse("3,4") == Pose(x=3.0, y=4.0, theta=0.0)
    assert Pose.parse("-3.5,-2,1.57") == Pose(x=-3.5, y=-2.0, theta=1.57)
    assert Point.parse(" 1.5 , -2 ") == Point(x=1.5, y=-2.0)


@pytest.mark.parametrize(
    ("cls", "text", "error"),
    [
        (Pose, "a,b", "--x 'a,b' is not X,Y[,THETA]"),
        (Pose, "1", "--x '1' is not X,Y[,THETA]"),
        (Pose, "1,2,3,4", "--x '1,2,3,4' is not X,Y[,THETA]"),
        (Pose, "nan,1", "--x nan,1: NaN is not a coordinate"),
        (Pose, "1e9,1", "--x 1e9,1: coordinates must lie within ±1,000,000 m, the heading within ±1000 rad"),
        (Pose, "1,1,inf", "--x 1,1,inf: inf is not a coordinate"),
        (Point, "1,2,3", "--x '1,2,3' is not X,Y in metres"),
        (Point, "", "--x '' is not X,Y in metres"),
        (Point, "1,-inf", "--x 1,-inf: -inf is not a coordinate"),
        (Point, "2e6,0", "--x 2e6,0: coordinates must lie within ±1,000,000 m"),
    ],
)
def test_parse_refuses_with_one_line_naming_the_option(cls, text, error):
    with pytest.raises(ValueError) as info:
        cls.parse(text, "--x")
    assert str(info.value).startswith(error) and "\n" not in str(info.value)


def test_parsed_values_are_finite_and_on_the_wire_limits():
    p = Pose.parse("1e6,-1e6,1000")
    assert all(math.isfinite(v) for v in (p.x, p.y, p.theta))


def test_msgspec_refusals_of_nan_and_infinity_name_them():
    import msgspec

    from protocol.codec import ProtocolError, decode
    from protocol.messages import TaskSubmission
    from protocol.messages.common import validation_reason

    one = {"x": 1.0, "y": 1.0}
    cases = [
        ({"start": {"x": math.nan, "y": 1.0}, "goal": one}, "NaN is not a coordinate - at `$.start.x`"),
        ({"start": one, "goal": {"x": 1.0, "y": math.inf}}, "inf is not a coordinate - at `$.goal.y`"),
        ({"start": one, "goal": one, "release_time": -math.inf}, "-inf is not a number - at `$.release_time`"),
    ]
    for data, reason in cases:
        with pytest.raises(msgspec.ValidationError) as info:
            msgspec.convert(data, TaskSubmission)
        assert validation_reason(info.value, data) == reason
        with pytest.raises(ProtocolError) as wire:  # off the wire too, as a station's intake sees it
            decode(msgspec.msgpack.encode(data), TaskSubmission, "k")
        assert str(wire.value) == f"bad TaskSubmission on k: {reason}"
    with pytest.raises(msgspec.ValidationError) as other:  # a finite value out of range keeps msgspec's words
        msgspec.convert({"start": {"x": 2e6, "y": 1.0}, "goal": {"x": 1.0, "y": 1.0}}, TaskSubmission)
    assert validation_reason(other.value, {}) == str(other.value) and "Expected `float` <=" in str(other.value)
