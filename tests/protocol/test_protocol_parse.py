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
        (Pose, "nan,1", "--x nan,1: coordinates must be finite"),
        (Pose, "1e9,1", "--x 1e9,1: coordinates must be finite"),
        (Pose, "1,1,inf", "--x 1,1,inf: coordinates must be finite"),
        (Point, "1,2,3", "--x '1,2,3' is not X,Y in metres"),
        (Point, "", "--x '' is not X,Y in metres"),
        (Point, "1,-inf", "--x 1,-inf: coordinates must be finite"),
    ],
)
def test_parse_refuses_with_one_line_naming_the_option(cls, text, error):
    with pytest.raises(ValueError) as info:
        cls.parse(text, "--x")
    assert str(info.value).startswith(error) and "\n" not in str(info.value)


def test_parsed_values_are_finite_and_on_the_wire_limits():
    p = Pose.parse("1e6,-1e6,1000")
    assert all(math.isfinite(v) for v in (p.x, p.y, p.theta))
