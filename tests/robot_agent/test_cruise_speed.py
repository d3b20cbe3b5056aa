"""The CID's V for CanContinue and CanReturn: a cruising speed, not the raw reading of one step."""

from __future__ import annotations

import pytest

from robot_agent.checks import CruiseSpeed


def test_before_driving_it_is_the_last_tasks_average():
    assert CruiseSpeed().value(0.42) == 0.42


def test_a_turn_on_the_spot_barely_moves_it():
    cruise = CruiseSpeed()
    for _ in range(100):  # 10 s at 0.45 m/s
        cruise.update(0.45, 0.1, start=0.4)
    before = cruise.value(0.4)
    for _ in range(10):  # then 1 s turning at 0.06 m/s
        cruise.update(0.06, 0.1, start=0.4)
    assert before == pytest.approx(0.43, abs=0.01)
    assert cruise.value(0.4) > 0.38  # the raw reading would say 0.06


def test_standing_does_not_count_and_it_never_goes_below_the_floor():
    cruise = CruiseSpeed()
    for _ in range(50):
        cruise.update(0.0, 0.1, start=0.3)
    assert cruise.smoothed is None
    for _ in range(2000):  # a long crawl
        cruise.update(0.06, 0.1, start=0.3)
    assert cruise.smoothed == pytest.approx(0.06, abs=1e-3)
    assert cruise.value(0.3) == 0.1
