"""The CID's inputs and outputs and how each architecture transforms them before the network.

Inputs are (d, np, B, V): path length m, number of path segments, battery %, speed m/s.
Outputs are (dT, dB): time in minutes and battery in percent.

``raw`` (the seed's network): values go in and come out as they are.
``log``  (the default): d, np and V enter as logarithms and the outputs are learned as
logarithms, so the network works on relative error (the accuracy criterion is relative) and
dT = d / (60 V) is linear in its inputs; the hidden layers learn what real data adds.
"""

from __future__ import annotations

import numpy as np

INPUTS = ("d", "np", "B", "V")
OUTPUTS = ("dT", "dB")
#: Offsets that keep logarithms finite for zero-length paths and zero outputs.
D_EPS, V_MIN, DT_EPS, DB_EPS = 0.1, 1e-3, 0.01, 0.05


def encode_inputs(x: np.ndarray, transform: str) -> np.ndarray:
    """(n, 4) raw inputs -> network features."""
    x = np.asarray(x, dtype=np.float64)
    if transform == "raw":
        return x
    if transform == "log":
        return np.stack(
            [np.log(x[:, 0] + D_EPS), np.log(x[:, 1] + 1.0), x[:, 2] / 100.0, np.log(np.maximum(x[:, 3], V_MIN))],
            axis=1,
        )
    raise ValueError(f"unknown input transform {transform!r} (expected 'raw' or 'log')")


def encode_outputs(y: np.ndarray, transform: str) -> np.ndarray:
    """(n, 2) raw targets (dT, dB) -> network targets."""
    y = np.asarray(y, dtype=np.float64)
    if transform == "raw":
        return y
    if transform == "log":
        return np.stack([np.log(np.maximum(y[:, 0], 0) + DT_EPS), np.log(np.maximum(y[:, 1], 0) + DB_EPS)], axis=1)
    raise ValueError(f"unknown output transform {transform!r}")


def decode_outputs(z: np.ndarray, transform: str) -> np.ndarray:
    """Network outputs -> (dT, dB), never negative."""
    if transform == "raw":
        return np.maximum(z, 0.0)
    if transform == "log":
        return np.maximum(np.exp(z) - np.array([DT_EPS, DB_EPS]), 0.0)
    raise ValueError(f"unknown output transform {transform!r}")


def accuracy(pred: np.ndarray, target: np.ndarray, tol: float = 0.05, floor: float = 1e-3) -> float:
    """Share of rows whose dT and dB are both within ``tol`` relative error (the seed's 5 %).

    ``floor`` is an absolute tolerance so a zero target does not demand an exact zero.
    """
    pred, target = np.asarray(pred), np.asarray(target)
    ok = np.abs(pred - target) <= np.maximum(tol * np.abs(target), floor)
    return float(ok.all(axis=1).mean()) if len(target) else 0.0
