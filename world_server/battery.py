"""Battery physics, vectorised over robots: motion and device power in, state of charge out.

Electrical power drawn by a robot (W), after Open-RMF's SimpleMotionPowerSink, plus turning and devices:

    P_kin   = m*a*v + I*alpha*w                     (only the positive part: no regeneration)
    P_roll  = mu*m*g*(|v_left| + |v_right|) / 2      (wheel speeds v -+ w*track/2; = mu*m*g*|v| straight)
    P       = (max(P_kin, 0) + P_roll) / efficiency + P_device

Discharge over a step, with usable energy E = capacity_wh * 3600 * health (J) and state of charge s in [0, 1]:

    ds = -P * k(s) * dt / E,      k(s) = 1 + sag_linear*(1 - s) + sag_low*exp(-s / sag_knee)

k models voltage sag: at constant power the current grows as the terminal voltage falls, so the same work
drains more charge when the battery is low. Charging (only while docked) is CC-CV:

    ds/dt = r_cc                                   for s < cv_start      (r_cc = charge_c_rate / 3600 * capacity / E)
    ds/dt = r_cc * max((1 - s) / (1 - cv_start), taper_floor)   above it, until s = 1

While docked the charger also feeds the devices. At s = 0 the robot is immobile until it charges.
"""

from __future__ import annotations

import numpy as np

from .params import BatteryParams


def drain_factor(soc: np.ndarray | float, p: BatteryParams) -> np.ndarray:
    """k(s): how much faster than nominal the charge falls at state of charge ``soc`` (0..1)."""
    soc = np.asarray(soc, dtype=np.float64)
    return 1.0 + p.sag_linear * (1.0 - soc) + p.sag_low * np.exp(-soc / p.sag_knee)


def electrical_power(
    mass: np.ndarray,
    inertia: np.ndarray,
    radius: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
    a: np.ndarray,
    alpha: np.ndarray,
    p: BatteryParams,
) -> np.ndarray:
    """Watts drawn from the battery by motion at speed ``v``, turn rate ``w`` and accelerations ``a``, ``alpha``."""
    kinetic = np.maximum(mass * a * v + inertia * alpha * w, 0.0)
    half_track = 0.5 * p.track_ratio * radius * np.abs(w)
    speed = np.abs(v)
    # (|v - wt/2| + |v + wt/2|) / 2 = max(|v|, |w| t / 2)
    rolling = p.friction_mu * mass * p.gravity * np.maximum(speed, half_track)
    return (kinetic + rolling) / p.efficiency + p.device_power_w


def charge_rate(soc: np.ndarray, nominal_j: np.ndarray, usable_j: np.ndarray, p: BatteryParams) -> np.ndarray:
    """CC-CV charging rate in state of charge per second."""
    cc = p.charge_c_rate / 3600.0 * nominal_j / usable_j
    taper = np.maximum((1.0 - soc) / (1.0 - p.cv_start), p.taper_floor)
    return np.where(soc < p.cv_start, cc, cc * np.minimum(taper, 1.0))


class BatteryBank:
    """The batteries of all robots as arrays; robot ``i`` is row ``i``."""

    def __init__(self, params: BatteryParams) -> None:
        self.p = params
        self.soc = np.zeros(0)
        self.nominal_j = np.zeros(0)
        self.usable_j = np.zeros(0)
        #: Energy drawn (J) and charged (J) per robot, for metrics.
        self.drawn_j = np.zeros(0)
        self.charged_j = np.zeros(0)

    def add(self, capacity_wh: float | None, health: float | None, initial_pct: float | None) -> int:
        p = self.p
        nominal = (capacity_wh or p.capacity_wh) * 3600.0
        usable = nominal * (health or p.health)
        pct = p.initial_pct if initial_pct is None else initial_pct
        self.soc = np.append(self.soc, min(max(pct, 0.0), 100.0) / 100.0)
        self.nominal_j = np.append(self.nominal_j, nominal)
        self.usable_j = np.append(self.usable_j, usable)
        self.drawn_j = np.append(self.drawn_j, 0.0)
        self.charged_j = np.append(self.charged_j, 0.0)
        return len(self.soc) - 1

    def step(self, power_w: np.ndarray, docked: np.ndarray, dt: float) -> None:
        """Drain every undocked robot by ``power_w`` for ``dt`` seconds and charge every docked one."""
        soc = self.soc
        drain = power_w * drain_factor(soc, self.p) * dt / self.usable_j
        gain = charge_rate(soc, self.nominal_j, self.usable_j, self.p) * dt
        new = np.where(docked, np.minimum(soc + gain, 1.0), np.maximum(soc - drain, 0.0))
        self.drawn_j += np.where(docked, 0.0, (soc - new) * self.usable_j)
        self.charged_j += np.where(docked, (new - soc) * self.usable_j, 0.0)
        self.soc = new

    @property
    def empty(self) -> np.ndarray:
        return self.soc <= 0.0

    @property
    def pct(self) -> np.ndarray:
        return np.clip(self.soc * 100.0, 0.0, 100.0)
