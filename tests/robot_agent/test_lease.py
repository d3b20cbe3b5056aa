"""The robot's lease (robot_agent/lease.py): no sub-task step once the owner station has been silent for
longer than the lease; a report to the owner at once and every HOLD_REPORT_S while on hold; the owner's
status of the task ends the hold (resume when it names this robot at its round, drop otherwise)."""

from __future__ import annotations

from protocol.lease import HOLD_REPORT_S, LEASE_S
from protocol.messages import TaskState, TaskStatus
from robot_agent.lease import OwnerLease


def status(state=TaskState.UNDERWAY, robot="r1", round_=1, t=0.0, task="s1-0001") -> TaskStatus:
    return TaskStatus(task_id=task, state=state, station="s1", robot=robot, round=round_, t=t)


def test_steps_go_on_while_the_owner_is_heard_within_the_lease():
    lease = OwnerLease()
    for t in range(0, 60):
        lease.heard_from("s1", float(t))  # StationInfo every simulated second
        assert lease.allows("s1-0001", 1, "s1", t + 0.5)
    assert lease.holds == 0


def test_an_owner_silent_for_longer_than_the_lease_stops_the_steps_until_it_answers(caplog):
    lease = OwnerLease()
    lease.heard_from("s1", 10.0)
    assert lease.allows("s1-0001", 1, "s1", 10.0 + LEASE_S)
    assert not lease.allows("s1-0001", 1, "s1", 10.0 + LEASE_S + 0.2)
    assert "lease: holding s1-0001 round 1 at t=16.20" in caplog.text
    # StationInfo alone does not end a hold: the owner must say whose the task is
    lease.heard_from("s1", 30.0)
    assert not lease.allows("s1-0001", 1, "s1", 30.0)
    # reports to the owner: at once, then every HOLD_REPORT_S
    assert lease.report_due(30.0) and not lease.report_due(30.0 + HOLD_REPORT_S / 2)
    assert lease.report_due(30.0 + HOLD_REPORT_S)
    lease.answered(status(round_=1, t=31.0), "s1", "r1", 31.0)
    assert "lease: s1 answered for s1-0001 at t=31.00: resuming" in caplog.text
    assert lease.allows("s1-0001", 1, "s1", 31.2)


def test_an_answer_naming_someone_else_ends_the_hold_as_a_drop(caplog):
    lease = OwnerLease()
    lease.heard_from("s1", 0.0)
    assert not lease.allows("s1-0001", 1, "s1", LEASE_S + 1)
    lease.answered(status(round_=0, robot="r3", t=8.0), "s1", "r1", 8.0)  # an older round: says nothing
    assert lease.hold == ("s1-0001", 1)
    lease.answered(status(state=TaskState.ASSIGNED, robot="r3", round_=2, t=9.0), "s1", "r1", 9.0)
    assert lease.hold is None and "answered for s1-0001 at t=9.00: dropping (assigned, r3, round 2)" in caplog.text


def test_a_hold_belongs_to_one_task_and_round():
    lease = OwnerLease()
    lease.heard_from("s1", 0.0)
    assert not lease.allows("s1-0001", 1, "s1", 7.0)
    lease.heard_from("s2", 7.0)
    assert lease.allows("s2-0001", 1, "s2", 7.0), "another owner's task, heard just now"
    assert lease.hold is None


def test_an_owner_never_heard_starts_the_lease_at_the_first_step():
    lease = OwnerLease()
    assert lease.allows("s1-0001", 1, "s1", 100.0)
    assert lease.allows("s1-0001", 1, "s1", 100.0 + LEASE_S)
    assert not lease.allows("s1-0001", 1, "s1", 100.0 + LEASE_S + 1)
