"""Regression tests for what fuzzing found in the shared protocol layer."""

from __future__ import annotations

import logging

import pytest

from protocol.keys import KeyGrammarError, Keys
from protocol.transport import LOG_FIRST, Inbox


@pytest.mark.parametrize(
    "key",
    [
        "btfleet/f/robot/a@b/bid/s1",  # a speaker btfleet could never have built
        "btfleet/f/robot/" + "x" * 70 + "/cmd_vel",
        "btfleet/f/robot/r1/bid/s 1",  # a subject with a space
    ],
)
def test_a_key_with_an_impossible_speaker_or_subject_is_refused(key):
    with pytest.raises(KeyGrammarError, match="invalid"):
        Keys("f").parse(key)


def test_a_query_wildcard_still_parses():
    assert Keys("f").parse("btfleet/f/station/*/tasks").speaker == "*"


def test_a_flood_of_bad_payloads_is_all_counted_but_not_all_logged(caplog):
    inbox = Inbox(Keys("f"), "robot r1")
    for i in range(500):
        inbox._queue.append(("btfleet/f/robot/r2/bid/r1", bytes([i % 256]) * 3, None))
    with caplog.at_level(logging.WARNING, logger="btfleet.transport"):
        assert inbox.drain() == []
    assert inbox.rejected["bid: ProtocolError"] == 500
    lines = [r for r in caplog.records if "dropped a message" in r.getMessage()]
    assert len(lines) == LOG_FIRST + 5  # the first ten, then the 100th, 200th, ... 500th
    assert "500 bid: ProtocolError so far" in lines[-1].getMessage()


@pytest.mark.parametrize(("radius", "mass", "text"), [(1e-200, 582.87, "radius"), (0.25, 1e-300, "mass")])
def test_the_world_refuses_a_body_it_cannot_simulate(radius, mass, text):
    """Found by the long fuzz run: a registration with radius 1e-200 m gave a body with moment 0.0, and the
    world's next pymunk step failed with an AssertionError that took the world process down."""
    from tests.world_server.conftest import ARENA
    from world_server.bodies import RobotSpec
    from world_server.maps import load_map
    from world_server.world import World

    world = World(load_map(ARENA), seed=0)
    with pytest.raises(ValueError, match=text):
        world.add_robot(RobotSpec("tiny", radius=radius, mass=mass))
    world.add_robot(RobotSpec("r1"))
    world.step()  # the world still steps
    assert len(world.robots) == 1
