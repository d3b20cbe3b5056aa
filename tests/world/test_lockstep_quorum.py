"""Lockstep's ``expect`` gates the start only: a participant that dies later does not stop the clock."""

from world_server.clock import Lockstep


def test_expect_holds_the_start_then_a_lost_participant_does_not_hold_the_clock():
    ls = Lockstep(expect=3)
    ls.join("robot", "r1", 0, 0.0)
    ls.join("robot", "r2", 0, 0.0)
    ls.done("robot", "r1", 0, 0.0)
    ls.done("robot", "r2", 0, 0.0)
    assert not ls.ready(0)  # two of three: step 0 holds
    ls.join("station", "s1", 0, 0.0)
    ls.done("station", "s1", 0, 0.0)
    assert ls.ready(0)
    ls.leave("robot", "r2")  # killed mid-run
    for who in (("robot", "r1"), ("station", "s1")):
        ls.done(*who, 1, 0.0)
    assert ls.ready(1)
    ls.leave("robot", "r1")
    ls.leave("station", "s1")
    assert not ls.ready(2)  # nobody left to wait for: the clock holds
