"""Retraining: the 20 % trigger, an atomic swap while another thread evaluates, learning, persistence."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import torch  # noqa: F401  (the real torch, never skipped)

from robot_agent.cid.inference import CIDModel, ModelSlot, packaged
from robot_agent.cid.store import CIDStore, Row
from robot_agent.cid.trainer import Trainer, load_model


def _real_rows(n: int, seed: int = 0) -> list[Row]:
    """'Real' experience: the robot is twice as slow as the synthetic rule and drains 3x the battery."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        d = float(rng.uniform(3, 60))
        v = float(rng.uniform(0.15, 0.45))
        dt = 2 * d / v / 60
        np_, batt = int(rng.integers(1, 6)), float(rng.uniform(30, 100))
        rows.append(Row(xI=float(i), yI=0, xF=float(i), yF=d, np=np_, d=d, B=batt, V=v, dT=dt, dB=15 * dt))
    return rows


def _store(tmp_path, rows: list[Row], trained: int = 0) -> CIDStore:
    s = CIDStore(tmp_path / "r.db")
    for r in rows[:trained]:
        s.add(r)
    s.mark_trained(s.snapshot()[0])
    for r in rows[trained:]:
        s.add(r)
    return s


@pytest.mark.parametrize(("new", "due"), [(20, False), (25, False), (26, True), (40, True)])
def test_retraining_triggers_only_above_20_percent_new(tmp_path, new, due):
    rows = _real_rows(100 + new)
    s = _store(tmp_path, rows, trained=100)  # 25 new of 125 is exactly 20 %: not above
    t = Trainer(ModelSlot(packaged("default")), s, max_epochs=1)
    assert t.should_train() is due
    assert t.on_recharge() is due
    if due:
        assert t.swap_if_ready(wait=True)


def test_too_few_rows_do_not_train(tmp_path):
    s = _store(tmp_path, _real_rows(5))
    assert s.new_fraction() == 1.0
    assert not Trainer(ModelSlot(packaged("default")), s, min_rows=20).on_recharge()


def test_swap_is_atomic_while_another_thread_evaluates():
    a = packaged("default")
    b = CIDModel(
        a.arch, a.activation, a.transform, tuple(w * 1.01 for w in a.weights), a.biases, a.x_mean, a.x_std,
        a.y_mean, a.y_std,
    )  # fmt: skip
    x = np.array([[float(d), 3, 70, 0.3] for d in range(1, 60)])
    out_a, out_b = a.predict_batch(x), b.predict_batch(x)
    assert not np.array_equal(out_a, out_b)
    slot = ModelSlot(a)
    stop = threading.Event()
    seen = {"a": 0, "b": 0, "torn": 0}

    def evaluate():
        while not stop.is_set():
            got = slot.model.predict_batch(x)
            key = "a" if np.array_equal(got, out_a) else "b" if np.array_equal(got, out_b) else "torn"
            seen[key] += 1

    worker = threading.Thread(target=evaluate)
    worker.start()
    for i in range(3000):
        slot.swap(b if i % 2 == 0 else a)
    stop.set()
    worker.join()
    assert seen["torn"] == 0 and seen["a"] + seen["b"] > 0
    assert slot.generation == 3000
    with pytest.raises(ValueError):
        a.weights[0][0, 0] = 1.0  # models are read-only


def test_retraining_on_a_thread_lowers_error_swaps_and_persists(tmp_path):
    rows = _real_rows(120, seed=1)
    s = _store(tmp_path, rows)
    slot = ModelSlot(load_model(s, "default"))
    trainer = Trainer(slot, s, max_epochs=150, seed=0)
    probe = _real_rows(40, seed=99)  # the robot's next tasks
    px = np.array([[r.d, r.np, r.B, r.V] for r in probe])
    py = np.array([[r.dT, r.dB] for r in probe])
    err_before = np.abs(slot.model.predict_batch(px) - py).mean(axis=0)
    old = slot.model

    # The control loop keeps evaluating from the current model while the copy trains.
    results = []
    assert trainer.on_recharge()
    while trainer.busy:
        results.append(slot.model.predict(10.0, 1, 50.0, 0.3))
        assert slot.model is old  # nothing changes until the deterministic swap point
        time.sleep(0.002)  # a control loop ticks; it does not spin on the GIL
    assert not trainer.on_recharge()  # a finished result waits for its swap; no second training
    assert trainer.swap_if_ready(wait=True)
    assert slot.model is not old and slot.generation == 1
    assert trainer.last_error == "" and trainer.last_report.rows == 120
    err_after = np.abs(slot.model.predict_batch(px) - py).mean(axis=0)
    assert (err_after < 0.3 * err_before).all(), (err_before, err_after)
    assert s.new_fraction() == 0.0 and not trainer.should_train()
    assert not trainer.swap_if_ready()  # nothing pending any more
    # A restarted robot loads what it learned.
    s.close()
    again = load_model(CIDStore(tmp_path / "r.db"), "default")
    assert np.array_equal(again.predict_batch(px), slot.model.predict_batch(px))
