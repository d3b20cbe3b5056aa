"""Training curves: the dissertation's Figure 29 (synthetic data) and Figure 30 (simulation data), averaged
over repeats."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_agent.cid import synthetic
from robot_agent.cid.inference import CIDModel


@dataclass(frozen=True)
class Curve:
    """Per-epoch mean over the repeats that were still training at that epoch."""

    name: str
    epochs: np.ndarray  # 1..E
    loss: np.ndarray
    train_accuracy: np.ndarray
    test_accuracy: np.ndarray
    runs: np.ndarray  # how many repeats reached this epoch
    epochs_to_target: list[int]  # per repeat (its last epoch)
    reached: list[bool]  # per repeat: the 96 % target met

    def rows(self) -> list[dict]:
        return [
            {
                "curve": self.name,
                "epoch": int(e),
                "loss": float(lo),
                "train_accuracy": float(a),
                "test_accuracy": float(t),
                "repeats": int(n),
            }
            for e, lo, a, t, n in zip(
                self.epochs, self.loss, self.train_accuracy, self.test_accuracy, self.runs, strict=True
            )
        ]


def mean_curve(name: str, histories: list[list]) -> Curve:
    """Average ``EpochLog`` histories of different lengths epoch by epoch."""
    longest = max(len(h) for h in histories)
    cols = {k: np.full((len(histories), longest), np.nan) for k in ("loss", "train_accuracy", "test_accuracy")}
    for i, h in enumerate(histories):
        for j, log in enumerate(h):
            for k in cols:
                cols[k][i, j] = getattr(log, k)
    runs = np.sum(~np.isnan(cols["loss"]), axis=0)
    with np.errstate(all="ignore"):
        means = {k: np.nanmean(v, axis=0) for k, v in cols.items()}
    return Curve(
        name,
        np.arange(1, longest + 1),
        means["loss"],
        means["train_accuracy"],
        means["test_accuracy"],
        runs,
        [len(h) for h in histories],
        [bool(h[-1].test_accuracy >= 0.96) for h in histories],
    )


def synthetic_curves(arch: str, repeats: int, seed: int, max_epochs: int, rows: int = 10_000) -> Curve:
    """Train ``arch`` from scratch on the synthetic data ``repeats`` times (data and init seeded per repeat)."""
    from robot_agent.cid import model  # torch

    histories = []
    for r in range(repeats):
        train, test = synthetic.generate(rows, seed + r).split(0.8, seed + r)
        _, hist = model.fit(train, test, arch=arch, seed=seed + r, max_epochs=max_epochs, target_accuracy=0.96)
        histories.append(hist)
    return mean_curve(f"synthetic/{arch}", histories)


def retrain(init: CIDModel, x: np.ndarray, y: np.ndarray, seed: int, max_epochs: int) -> tuple[CIDModel, list]:
    """Fine-tune ``init`` on simulation rows as the robot does (80/20 split when there are 10 rows or more)."""
    from robot_agent.cid import model  # torch

    data = synthetic.Dataset(x, y)
    if len(data) >= 10:
        train, test = data.split(0.8, seed)
    else:
        train, test = data, data
    return model.fit(train, test, arch=init.arch, seed=seed, init=init, max_epochs=max_epochs, target_accuracy=0.96)
