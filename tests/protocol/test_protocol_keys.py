"""Key grammar: who speaks, on what, for whom; and parsing keys back to message types."""

from __future__ import annotations

import pytest

from protocol import keys
from protocol.keys import KeyGrammarError, Keys
from protocol.messages import Bid, RobotState


def test_keys_name_the_speaker_and_subject():
    k = Keys("demo")
    assert k.key(keys.BID, "r1", "s1") == "btfleet/demo/robot/r1/bid/s1"
    assert k.key(keys.ROBOT_STATE, keys.WORLD_ID, "r2") == "btfleet/demo/world/main/state/r2"
    assert k.key(keys.ANNOUNCE, "r3", role="robot") == "btfleet/demo/robot/r3/announce"
    assert k.any_speaker(keys.BID, "s1") == "btfleet/demo/robot/*/bid/s1"
    assert k.alive("station", "s1") == "btfleet/demo/station/s1/alive"


def test_parse_maps_keys_back_to_types():
    k = Keys("demo")
    assert k.parse("btfleet/demo/robot/r1/bid/s1").topic.type is Bid
    parts = k.parse("btfleet/demo/world/main/state/r2")
    assert parts.topic.type is RobotState and parts.subject == "r2" and parts.speaker == "main"


def test_every_topic_round_trips_through_parse():
    k = Keys("f")
    for topic in keys.TOPICS:
        for role in topic.roles:
            key = k.key(topic, "x1", "y1" if topic.subject else None, role)
            parts = k.parse(key)
            assert (parts.topic, parts.role, parts.speaker) == (topic, role, "x1")


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda k: k.key(keys.BID, "r1"), "needs a auctioneer id"),
        (lambda k: k.key(keys.CLOCK, "main", "r1"), "takes no subject"),
        (lambda k: k.key(keys.BID, "r 1", "s1"), "invalid robot id 'r 1'"),
        (lambda k: k.key(keys.BID, "r1", "s1", role="station"), "role 'station' does not speak on topic 'bid'"),
        (lambda k: k.parse("btfleet/other/robot/r1/bid/s1"), "is not of the form btfleet/f/"),
        (lambda k: k.parse("btfleet/f/robot/r1/dance"), "role 'robot' has no topic 'dance'"),
        (lambda k: k.parse("btfleet/f/robot/r1/bid"), "expects one subject"),
    ],
)
def test_bad_keys_are_explained(call, message):
    with pytest.raises(KeyGrammarError, match=message.replace("(", r"\(")):
        call(Keys("f"))


def test_bad_fleet_name_is_refused():
    with pytest.raises(KeyGrammarError, match="invalid fleet name"):
        Keys("my fleet/**")
