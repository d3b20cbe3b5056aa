"""A robot retrains its CID while docked, and its predictions on the next tasks get better."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.e2e


def _docked(observer):
    observer.poll()
    state = observer.others.get("r1")
    return state is not None and state.docked


def _task(s, observer, start, goal):
    s.wait(lambda: _docked(observer), 60, "r1 docked")  # the station's polling paces the world
    task = s.task(start, goal)
    s.assign(task, "r1")
    return s.wait_completed(task.header.id, 60)


def test_retrains_while_docked_and_predicts_the_next_task_better(start_world, start_robot, station, observer, tmp_path):
    start_world()
    s = station()
    # The synthetic data says 5 %/min; this robot's 20 Wh battery drains about 1.7 %/min at cruise.
    start_robot("r1", "--spawn", "4,4,0", "--retrain-min-rows", "3")
    first = _task(s, observer, (4.0, 6.0), (9.0, 6.0))
    # Back on the dock with 4 new rows (> 20 %): it trains on the worker thread while charging.
    second = _task(s, observer, (4.0, 2.0), (9.0, 2.0))  # bid before the swap, the swap on undocking
    trained = [i for i in s.heard.infos if i.robot == "r1" and i.cid_trained_at is not None]
    assert trained, "no RobotInfo reported a retrained CID"
    third = _task(s, observer, (4.0, 6.0), (9.0, 6.0))  # bid with the retrained network

    def error(p):
        return abs(p.dB_pred_pct - p.dB_actual_pct), abs(p.dT_pred_min - p.dT_actual_min)

    before, after = error(first), error(third)
    print(f"retrain: dB error {before[0]:.3f} -> {after[0]:.3f} %, dT error {before[1]:.4f} -> {after[1]:.4f} min")
    assert first.dB_pred_pct > first.dB_actual_pct * 1.5, f"the initial CID should overestimate: {first}"
    assert after[0] < before[0] * 0.5, f"dB error {before[0]:.3f} -> {after[0]:.3f} %"
    assert after[1] <= before[1] + 0.02, f"dT error {before[1]:.3f} -> {after[1]:.3f} min"
    assert second.dB_pred_pct == pytest.approx(first.dB_pred_pct, rel=0.3)  # still the synthetic network
