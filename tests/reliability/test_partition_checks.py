"""The lease-rule invariant of ``fleet/chaos/partition_checks.py`` on hand-written records: a robot that came
back from an outage, won its task again and completed it keeps the rule, even when the station records the
completion at the report's own simulated time; a robot that works on a task the record gave away breaks it."""

from __future__ import annotations

from types import SimpleNamespace

from fleet.chaos.partition_checks import Report, _partitioned_hold


def _event(t: float, state: str, robot: str | None, round_: int) -> dict:
    return {"task_id": "s1-0001", "t": t, "state": state, "robot": robot, "round": round_, "reason": "-"}


def _chaos() -> SimpleNamespace:
    claims = SimpleNamespace(samples={"r3": [(19.0, None), (19.9, "s1-0001")]})
    return SimpleNamespace(outages=[("b", 20.0, 35.0)], placement={"r3": "b"}, claims=claims)


AUDIT = [
    _event(20.0, "assigned", "r3", 2),
    _event(32.0, "queued", None, 2),
    _event(37.0, "assigned", "r3", 4),
    _event(58.4, "underway", "r3", 4),
]


def test_a_robot_won_again_and_completing_at_the_records_time_keeps_the_rule():
    audit = [*AUDIT, _event(58.6, "completed", "r3", 4)]
    reports = [Report(58.4, "r3", "s1-0001", 4, "underway", 2), Report(58.6, "r3", "s1-0001", 4, "completed", 2)]
    inv = _partitioned_hold(None, _chaos(), reports, {"r3": ""}, audit)
    assert inv.held, inv.detail
    assert "1 heard their station's answer before any step" in inv.detail


def test_a_robot_working_on_a_task_given_to_another_breaks_the_rule():
    audit = [*AUDIT[:2], _event(37.0, "assigned", "r1", 4), _event(58.6, "completed", "r1", 4)]
    reports = [Report(50.0, "r3", "s1-0001", 2, "underway", 1)]
    inv = _partitioned_hold(None, _chaos(), reports, {"r3": ""}, audit)
    assert not inv.held
    assert "r3 advanced s1-0001 at t=50.0 after the outage (20.0-35.0) without a hold" in inv.detail
