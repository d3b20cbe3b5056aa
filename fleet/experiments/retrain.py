"""Retrain copies of each robot's CID on what it recorded in the first pass of the grid.

Robot ``rk`` takes part in every scenario with NR >= k; its rows from all of them are its experience of
"the first simulation". The learned weights go into a copy of its database, which `btfleet run
--cid-from` then hands to the robot.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fleet.experiments.curves import Curve, mean_curve, retrain
from robot_agent.cid.inference import packaged
from robot_agent.cid.store import CIDStore


@dataclass(frozen=True)
class Retrained:
    robot: str
    rows: int
    epochs: int
    test_accuracy: float
    mae_before: tuple[float, float]  # (dT min, dB %) of the packaged network on the robot's rows
    mae_after: tuple[float, float]  # the same for the retrained one


def pooled_rows(run_dirs: list[Path], robot: str) -> tuple[np.ndarray, np.ndarray]:
    """Every (d, np, B, V) -> (dT, dB) row ``robot`` wrote in ``run_dirs`` with a path (d > 0)."""
    xs, ys = [np.zeros((0, 4))], [np.zeros((0, 2))]
    for run in run_dirs:
        db = run / "cid" / f"{robot}.db"
        if not db.is_file():
            continue
        store = CIDStore(db)
        try:
            _, x, y = store.snapshot()
        finally:
            store.close()
        keep = x[:, 0] > 0
        xs.append(x[keep])
        ys.append(y[keep])
    return np.concatenate(xs), np.concatenate(ys)


def retrain_fleet(
    run_dirs: list[Path], robots: list[str], out: Path, *, arch: str, seed: int, repeats: int, max_epochs: int
) -> tuple[list[Retrained], Curve]:
    """Write ``out/cid/<robot>.db`` with retrained weights for every robot; the mean curve over robots x repeats.

    The repeats only feed the curve (Figure 30); the first repeat's weights are the ones saved.
    """
    cid = out / "cid"
    cid.mkdir(parents=True, exist_ok=True)
    done, histories = [], []
    for i, robot in enumerate(robots):
        x, y = pooled_rows(run_dirs, robot)
        if len(x) == 0:
            continue
        saved = None
        for r in range(repeats):
            model, hist = retrain(packaged(arch), x, y, seed + 1000 * i + r, max_epochs)
            histories.append(hist)
            if saved is None:
                saved = (model, hist)
        model, hist = saved
        src = next(d / "cid" / f"{robot}.db" for d in run_dirs if (d / "cid" / f"{robot}.db").is_file())
        dst = cid / f"{robot}.db"
        shutil.copy2(src, dst)
        store = CIDStore(dst)
        try:
            store.save_weights(arch, model.to_bytes(), rows_used=len(x))
        finally:
            store.close()
        before = np.abs(packaged(arch).predict_batch(x) - y).mean(axis=0)
        after = np.abs(model.predict_batch(x) - y).mean(axis=0)
        done.append(
            Retrained(
                robot,
                len(x),
                len(hist),
                float(hist[-1].test_accuracy),
                tuple(map(float, before)),
                tuple(map(float, after)),
            )
        )
    if not histories:
        raise ValueError("no robot recorded any CID row in the first pass: nothing to retrain on")
    return done, mean_curve(f"simulation/{arch}", histories)
