"""The seed's synthetic training data (3.3.6), identical for every robot.

Start and goal uniform in [-50, 50] m, battery 10-100 %, speed 0.1-0.5 m/s, D the Euclidean
distance (so d = D and np = 1), dT = (D / V) / 60 minutes, and the battery drains at 5 % per
minute: dB = 5 x dT. (The seed's formula reads dB = dT x 0.05, which contradicts its own
"5 % per minute"; we follow the rate in words.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BATTERY_PCT_PER_MIN = 5.0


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


def generate(n: int = 10_000, seed: int = 0) -> Dataset:
    """``n`` synthetic rows from a generator seeded with ``seed``."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(-50.0, 50.0, size=(n, 2))
    goal = rng.uniform(-50.0, 50.0, size=(n, 2))
    battery = rng.uniform(10.0, 100.0, size=n)
    speed = rng.uniform(0.1, 0.5, size=n)
    dist = np.hypot(*(goal - start).T)
    dt = dist / speed / 60.0
    db = dt * BATTERY_PCT_PER_MIN
    x = np.stack([dist, np.ones(n), battery, speed], axis=1)
    return Dataset(x, np.stack([dt, db], axis=1))
