"""Battery physics through a real world process: speed, state of charge, docking, empty battery."""

from __future__ import annotations

import pytest

from protocol.messages import Pose
from tests.world_server.conftest import step_all

pytestmark = pytest.mark.e2e


def _drop(before, after) -> float:
    return before.battery_pct - after.battery_pct


def test_drains_faster_at_higher_speed_and_at_low_charge(start_world, robots):
    start_world("--expect", "4")
    fast, slow, high, low = robots("fast"), robots("slow"), robots("high"), robots("low")
    assert fast.register(spawn=Pose(x=5.0, y=1.0), initial_battery_pct=90.0).accepted
    assert slow.register(spawn=Pose(x=5.0, y=3.0), initial_battery_pct=90.0).accepted
    assert high.register(spawn=Pose(x=10.0, y=5.0), initial_battery_pct=90.0).accepted
    assert low.register(spawn=Pose(x=10.0, y=7.0), initial_battery_pct=8.0).accepted
    clients = [fast, slow, high, low]
    cmds = [(0.5, 0.0), (0.1, 0.0), None, None]
    for _ in range(20):  # reach cruise speed before measuring
        step_all(clients, cmds)
    start = step_all(clients, cmds)
    for _ in range(40):
        step_all(clients, cmds)
    end = [c.await_step() for c in clients]
    d_fast, d_slow, d_high, d_low = (_drop(a, b) for a, b in zip(start, end, strict=True))
    assert end[0].velocity.v == pytest.approx(0.5, abs=0.01) and end[1].velocity.v == pytest.approx(0.1, abs=0.01)
    assert d_slow > 0 and d_fast > 1.5 * d_slow, f"fast drained {d_fast:.3f} %, slow {d_slow:.3f} %"
    assert d_high > 0 and d_low > 1.2 * d_high, f"at 8 % it drained {d_low:.3f} %, at 90 % {d_high:.3f} %"


def test_charges_only_when_docked_cc_then_cv(start_world, robots):
    start_world("--expect", "2")
    docked, away = robots("docked"), robots("away")
    assert away.register(initial_battery_pct=50.0).accepted  # no spawn given: the arena's spawn point first
    assert docked.register(initial_battery_pct=50.0).accepted  # then the station's free dock
    clients = [docked, away]
    first = step_all(clients, [None, None])
    by_id = {s.robot: s for s in first}
    assert by_id["away"].pose.x == pytest.approx(1.0) and not by_id["away"].docked
    assert by_id["docked"].pose.x == pytest.approx(3.5) and by_id["docked"].pose.y == pytest.approx(8.0)
    for _ in range(20):
        step_all(clients, [None, None])
    s_docked, s_away = (c.await_step() for c in clients)
    assert s_docked.docked and s_docked.dock_station == "s1"
    assert s_docked.battery_pct > 50.5, "a docked robot charges"
    assert s_away.battery_pct < 50.0 and not s_away.docked, "an undocked robot never charges"
    assert any(e.kind == "docked" and e.robot == "docked" and e.other == "s1" for e in docked.events)
    # CC-CV: fast up to 80 %, then the rate tapers.
    rate_cc = (s_docked.battery_pct - 50.0) / 20
    while docked.await_step().battery_pct < 92.0:
        step_all(clients, [None, None])
    before = docked.await_step().battery_pct
    step_all(clients, [None, None])
    rate_cv = docked.await_step().battery_pct - before
    assert 0 < rate_cv < 0.5 * rate_cc, f"CC {rate_cc:.3f} %/step, CV {rate_cv:.3f} %/step"
    # Leaving the dock stops the charging.
    for _ in range(10):
        step_all(clients, [(0.3, 0.0), None])
    out = docked.await_step()
    assert not out.docked
    later = [step_all(clients, [(0.0, 0.0), None]) for _ in range(10)][-1][0]
    assert later.battery_pct < out.battery_pct


def test_empty_battery_makes_the_robot_immobile(start_world, robots):
    start_world()
    r = robots("r1")
    assert r.register(spawn=Pose(x=5.0, y=5.0), initial_battery_pct=0.5).accepted
    r.await_step()
    end = r.drive(0.5, 0.0, 20)
    assert end.battery_pct == 0.0 and end.immobile
    moved = r.drive(0.5, 0.0, 20)
    assert abs(moved.velocity.v) < 1e-3 and moved.pose.x == pytest.approx(end.pose.x, abs=1e-3)
    assert any(e.kind == "battery_empty" and e.robot == "r1" for e in r.events)
