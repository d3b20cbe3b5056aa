"""The seed's synthetic training data (3.3.6), identical for every robot.

Start and goal uniform in [-50, 50] m, battery 10-100 %, speed 0.1-0.5 m/s, D the Euclidean
distance (so d = D and np = 1), dT = (D / V) / 60 minutes. The battery rule has two readings
(``BATTERY_RULES``): the seed's words, "5 % per minute" (``words``: dB = 5 x dT, the default profile),
and its formula as written, dB = dT x 0.05 with B in % (``formula``: the seed profile).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Battery % per minute of each reading of the seed's rule (``synthetic_battery`` in protocol.profiles).
BATTERY_RULES = {"words": 5.0, "formula": 0.05}


@dataclass(frozen=True)
class Dataset:
    """Inputs (n, 4) = (d, np, B, V) and targets (n, 2) = (dT, dB)."""

    x: np.ndarray
    y: np.ndarray

    def split(self, train_fraction: float = 0.8, seed: int = 0) -> tuple[Dataset, Dataset]:
        """A seeded shuffle, then the first ``train_fraction`` for training and the rest for testing."""
        order = np.random.default_rng(seed).permutation(len(self.x))
        cut = round(train_fraction * len(self.x))
        a, b = order[:cut], order[cut:]
        return Dataset(self.x[a], self.y[a]), Dataset(self.x[b], self.y[b])

    def __len__(self) -> int:
        return len(self.x)


def generate(n: int = 10_000, seed: int = 0, rule: str = "words") -> Dataset:
    """``n`` synthetic rows from a generator seeded with ``seed``, with the battery rule ``rule``."""
    if rule not in BATTERY_RULES:
        raise ValueError(f"unknown battery rule {rule!r} (expected one of {', '.join(BATTERY_RULES)})")
    rng = np.random.default_rng(seed)
    start = rng.uniform(-50.0, 50.0, size=(n, 2))
    goal = rng.uniform(-50.0, 50.0, size=(n, 2))
    battery = rng.uniform(10.0, 100.0, size=n)
    speed = rng.uniform(0.1, 0.5, size=n)
    dist = np.hypot(*(goal - start).T)
    dt = dist / speed / 60.0
    db = dt * BATTERY_RULES[rule]
    x = np.stack([dist, np.ones(n), battery, speed], axis=1)
    return Dataset(x, np.stack([dt, db], axis=1))
