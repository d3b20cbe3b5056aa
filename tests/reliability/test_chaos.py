"""The chaos harness's own logic: fault specs, and invariant checks that fail when they should."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from fleet.chaos.harness import check, double_holders
from fleet.chaos.plan import FaultSpecError, ProcessFault, parse_spec


def test_a_fault_spec_parses_into_message_and_process_faults():
    plan = parse_spec("loss=0.2; delay=0.1; topics=announce,bid; kill-robot@30; hang-robot:r2@20:5; kill-station@40")
    assert plan.messages == {"drop": 0.2, "delay": 0.1} and plan.topics == ("announce", "bid")
    assert plan.process == [
        ProcessFault("hang-robot", 20, 5, "r2"),
        ProcessFault("kill-robot", 30, 0, None),
        ProcessFault("kill-station", 40, 1, None),
    ]
    env = plan.env(7)
    assert env == {"BTFLEET_TEST_FAULTS": "drop=0.2,delay=0.1", "BTFLEET_TEST_FAULT_TOPICS": "announce,bid",
                   "BTFLEET_TEST_FAULT_SEED": "7"}  # fmt: skip
    assert parse_spec("none").env(1) == {} and str(parse_spec("none")) == "none"


@pytest.mark.parametrize(
    ("spec", "text"),
    [
        ("loss=1.5", "between 0 and 1"),
        ("explode-robot@3", "unknown kind"),
        ("kill-robot@soon", "expected kill-robot"),
        ("kill-robot:r 1@3", "invalid process id"),
        ("hang-robot@3:99999", "out of range"),
        ("topics=announce,dance", "unknown topic"),
        ("loss=0.6; delay=0.6", "more than 1"),
    ],
)
def test_a_bad_fault_spec_is_a_clear_error(spec, text):
    with pytest.raises(FaultSpecError, match=text):
        parse_spec(spec)


def test_double_holders_allows_a_handover_but_not_two_holders():
    handover = {"s1-0001": [("r1", 0.0, 20.0), ("r2", 17.0, 40.0)]}
    assert double_holders(handover) == []
    both = {"s1-0001": [("r1", 0.0, 30.0), ("r2", 10.0, 40.0)]}
    assert double_holders(both) == ["s1-0001: r1 and r2 both held it for 20.0 s from t=10.0"]


def _records(**overrides):
    """(run, chaos) as ``check`` reads them, with ``overrides`` on either."""
    claims = SimpleNamespace(intervals=lambda killed: {"s1-0001": [("r1", 0.0, 10.0)]})
    run = {
        "task_ids": ["s1-0001", "s1-0002"],
        "obs": SimpleNamespace(events=[{"kind": "completed", "task_id": "s1-0001"}]),
        "state": SimpleNamespace(crashes=[SimpleNamespace(name="robot@r1")]),
    }
    chaos = {
        "final": {"s1-0001": {"state": "completed", "reason": ""}, "s1-0002": {"state": "failed", "reason": "x"}},
        "audit": {"s1": [{"task_id": "s1-0001", "state": "completed"}]},
        "claims": claims,
        "robot_killed_at": {},
        "restarts": [{"station": "s1", "before": ["s1-0001"], "after": ["s1-0001", "s1-0002"]}],
        "killed": {"robot@r1"},
    }
    unknown = set(overrides) - set(run) - set(chaos)
    assert not unknown, unknown
    run.update((k, v) for k, v in overrides.items() if k in run)
    chaos.update((k, v) for k, v in overrides.items() if k in chaos)
    return SimpleNamespace(**run), SimpleNamespace(**chaos)


def test_every_invariant_holds_for_a_clean_record():
    assert [i.held for i in check(*_records())] == [True] * 5


@pytest.mark.parametrize(
    ("overrides", "broken"),
    [
        ({"final": {"s1-0001": {"state": "underway", "reason": ""}}}, 0),
        ({"final": {"s1-0001": {"state": "completed", "reason": ""}, "s1-0002": {"state": "failed", "reason": ""}}}, 0),
        ({"audit": {"s1": [{"task_id": "s1-0001", "state": "completed"}] * 2}}, 1),
        ({"obs": SimpleNamespace(events=[{"kind": "completed", "task_id": "s1-0001"}] * 2)}, 1),
        ({"claims": SimpleNamespace(intervals=lambda k: {"s1-0001": [("r1", 0, 30), ("r2", 5, 30)]})}, 2),
        ({"restarts": [{"station": "s1", "before": ["s1-0001", "s1-0003"], "after": ["s1-0001"]}]}, 3),
        ({"killed": set()}, 4),
    ],
)
def test_each_invariant_breaks_when_its_record_says_so(overrides, broken):
    held = [i.held for i in check(*_records(**overrides))]
    assert held == [i != broken for i in range(5)], held
