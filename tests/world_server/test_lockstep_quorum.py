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


def test_a_keep_alive_keeps_a_slow_participant_in_without_ending_its_step():
    ls = Lockstep(expect=2, timeout=10.0)
    for who in (("robot", "r1"), ("robot", "r2")):
        ls.done(*who, 0, 0.0)
    assert ls.ready(0)
    ls.done("robot", "r1", 1, 1.0)
    # r2 works on step 1 for 25 s (a bid burst), repeating StepDone(0) every few seconds
    for now in (4.0, 8.0, 12.0, 16.0, 20.0, 24.0):
        ls.done("robot", "r2", 0, now)
        assert not ls.ready(1) and ls.evict_silent(1, now + 1.0) == []
    ls.done("robot", "r2", 1, 26.0)
    assert ls.ready(1) and ls.evicted == []
    ls.done("robot", "r1", 2, 27.0)
    assert [m.id for m in ls.evict_silent(2, 37.5)] == ["r2"]  # silent 11.5 s: a hung robot still goes
