"""The battery model as pure functions: motion power, voltage sag, CC-CV charging, the bank of robots."""

from __future__ import annotations

import numpy as np
import pytest

from world_server.battery import BatteryBank, charge_rate, drain_factor, electrical_power
from world_server.params import BatteryParams, ParamError, build

P = BatteryParams()


def _power(v=0.0, w=0.0, a=0.0, alpha=0.0, mass=20.0):
    one = np.array
    return float(
        electrical_power(one([mass]), one([0.6]), one([0.25]), one([v]), one([w]), one([a]), one([alpha]), P)[0]
    )


def test_motion_power_follows_the_formula():
    assert _power() == pytest.approx(P.device_power_w)
    rolling = P.friction_mu * 20 * P.gravity * 0.5 / P.efficiency
    assert _power(v=0.5) == pytest.approx(P.device_power_w + rolling)
    assert _power(v=0.5, a=0.5) == pytest.approx(P.device_power_w + rolling + 20 * 0.5 * 0.5 / P.efficiency)
    assert _power(v=0.5, a=-0.5) == pytest.approx(_power(v=0.5)), "braking recovers nothing"
    assert _power(v=0.5) > _power(v=0.2) > _power()
    assert _power(w=1.0) > _power(), "turning in place rolls the wheels"
    assert _power(v=0.5, mass=40) > _power(v=0.5, mass=20)


def test_drain_grows_at_low_charge():
    k = drain_factor(np.linspace(0, 1, 11), P)
    assert np.all(np.diff(k) < 0) and k[-1] == pytest.approx(1.0, abs=1e-3) and k[1] > 1.2


def test_cc_cv_charging():
    soc = np.array([0.1, 0.5, 0.79, 0.85, 0.95, 0.999])
    rate = charge_rate(soc, np.full(6, 72000.0), np.full(6, 72000.0), P)
    assert rate[0] == rate[1] == rate[2] == pytest.approx(P.charge_c_rate / 3600)
    assert rate[2] > rate[3] > rate[4] > rate[5] > 0


def test_bank_charges_only_docked_and_stops_at_empty():
    bank = BatteryBank(P)
    bank.add(None, None, 50.0)
    bank.add(None, 0.5, 50.0)  # half health: half the usable energy
    bank.add(None, None, 0.01)
    for _ in range(100):
        bank.step(np.array([20.0, 20.0, 20.0]), np.array([False, False, False]), 1.0)
    assert 0 < bank.pct[1] < bank.pct[0] < 50.0
    assert bank.empty.tolist() == [False, False, True] and bank.pct[2] == 0.0
    before = bank.pct.copy()
    bank.step(np.array([20.0, 20.0, 20.0]), np.array([True, False, True]), 10.0)
    assert bank.pct[0] > before[0] and bank.pct[1] < before[1] and bank.pct[2] > 0
    assert bank.drawn_j[0] > 0 and bank.charged_j[0] > 0 and bank.charged_j[1] == 0


def test_full_charge_in_finite_time():
    bank = BatteryBank(P)
    bank.add(None, None, 0.0)
    minutes = 0
    while bank.pct[0] < 100.0 and minutes < 600:
        bank.step(np.array([8.0]), np.array([True]), 60.0)
        minutes += 1
    to_80 = 0.8 / (P.charge_c_rate / 60)
    assert bank.pct[0] == 100.0 and to_80 < minutes < 5 * to_80


def test_parameters_are_checked():
    assert build(BatteryParams, {"capacity_wh": 5}, "battery").capacity_wh == 5.0
    with pytest.raises(ParamError, match=r"\[battery\] capacity_wh = -1: must be > 0"):
        build(BatteryParams, {"capacity_wh": -1}, "battery")
    with pytest.raises(ParamError, match="expected a number"):
        build(BatteryParams, {"health": "good"}, "battery")
