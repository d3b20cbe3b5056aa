"""CID inference without torch: a numpy forward pass over exported weights.

A robot process loads a :class:`CIDModel` (from its database or the packaged initial weights)
and evaluates it in its control loop; torch is only needed to train. A model is immutable
(its arrays are read-only), so swapping one reference for another is atomic for readers.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from .features import decode_outputs, encode_inputs

ARCHS = ("default", "paper")
_ACTIVATIONS = {
    "linear": lambda z: z,
    "tanh": np.tanh,
    "relu": lambda z: np.maximum(z, 0.0),
}


@dataclass(frozen=True)
class CIDModel:
    """Weights and normalisation of one CID network; ``predict`` maps (d, np, B, V) to (dT, dB)."""

    arch: str
    activation: str
    transform: str
    weights: tuple[np.ndarray, ...]  # (out, in) matrices, torch's layout
    biases: tuple[np.ndarray, ...]
    x_mean: np.ndarray
    x_std: np.ndarray
    y_mean: np.ndarray
    y_std: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.activation not in _ACTIVATIONS:
            raise ValueError(f"CID model: unknown activation {self.activation!r}")
        if len(self.weights) != len(self.biases) or not self.weights:
            raise ValueError("CID model: needs as many bias vectors as weight matrices, at least one")
        if self.weights[0].shape[1] != 4 or self.weights[-1].shape[0] != 2:
            raise ValueError(f"CID model: expected 4 inputs and 2 outputs, got {self._shape()}")
        for a in (*self.weights, *self.biases, self.x_mean, self.x_std, self.y_mean, self.y_std):
            a.flags.writeable = False

    def _shape(self) -> str:
        return "-".join([str(self.weights[0].shape[1]), *(str(w.shape[0]) for w in self.weights)])

    @property
    def layout(self) -> str:
        """Layer sizes, e.g. ``4-20-20-2``."""
        return self._shape()

    def predict_batch(self, x: np.ndarray) -> np.ndarray:
        """(n, 4) inputs (d, np, B, V) -> (n, 2) outputs (dT minutes, dB %)."""
        h = (encode_inputs(np.asarray(x, dtype=np.float64).reshape(-1, 4), self.transform) - self.x_mean) / self.x_std
        act = _ACTIVATIONS[self.activation]
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w.T + b
            if i < last:
                h = act(h)
        return decode_outputs(h * self.y_std + self.y_mean, self.transform)

    def predict(self, d: float, np_: float, battery: float, speed: float) -> tuple[float, float]:
        """One evaluation: predicted (dT minutes, dB %) of a path of length ``d`` with ``np_`` segments."""
        out = self.predict_batch(np.array([[d, np_, battery, speed]]))[0]
        return float(out[0]), float(out[1])

    # -- persistence (npz bytes: arrays plus a JSON header) ------------------------------------

    def to_bytes(self) -> bytes:
        header = {"arch": self.arch, "activation": self.activation, "transform": self.transform, "meta": self.meta}
        arrays = {f"w{i}": w for i, w in enumerate(self.weights)} | {f"b{i}": b for i, b in enumerate(self.biases)}
        arrays |= {"x_mean": self.x_mean, "x_std": self.x_std, "y_mean": self.y_mean, "y_std": self.y_std}
        buf = io.BytesIO()
        np.savez_compressed(buf, header=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8), **arrays)
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes, source: str = "<bytes>") -> CIDModel:
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                header = json.loads(bytes(z["header"]).decode())
                n = sum(1 for k in z.files if k.startswith("w"))
                return cls(
                    arch=header["arch"],
                    activation=header["activation"],
                    transform=header["transform"],
                    weights=tuple(np.array(z[f"w{i}"], dtype=np.float64) for i in range(n)),
                    biases=tuple(np.array(z[f"b{i}"], dtype=np.float64) for i in range(n)),
                    x_mean=np.array(z["x_mean"], dtype=np.float64),
                    x_std=np.array(z["x_std"], dtype=np.float64),
                    y_mean=np.array(z["y_mean"], dtype=np.float64),
                    y_std=np.array(z["y_std"], dtype=np.float64),
                    meta=header.get("meta", {}),
                )
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
            raise ValueError(f"{source}: not a CID weights file ({exc})") from exc

    def save(self, path: str | Path) -> None:
        Path(path).write_bytes(self.to_bytes())

    @classmethod
    def load(cls, path: str | Path) -> CIDModel:
        return cls.from_bytes(Path(path).read_bytes(), str(path))


def packaged(arch: str = "default", battery: str = "words") -> CIDModel:
    """The initial weights shipped with btfleet, trained on the seed's synthetic data with the battery rule
    ``battery`` (``synthetic.BATTERY_RULES``): ``<arch>.npz`` for ``words``, ``<arch>-formula.npz``."""
    if arch not in ARCHS:
        raise ValueError(f"unknown CID architecture {arch!r} (expected one of {', '.join(ARCHS)})")
    if battery not in ("words", "formula"):
        raise ValueError(f"unknown synthetic battery rule {battery!r} (expected words or formula)")
    name = f"{arch}.npz" if battery == "words" else f"{arch}-{battery}.npz"
    data = resources.files("robot_agent.cid").joinpath("weights", name).read_bytes()
    return CIDModel.from_bytes(data, f"robot_agent/cid/weights/{name}")


class ModelSlot:
    """The robot's current model. Readers take ``slot.model`` once per decision; ``swap`` replaces it.

    A Python attribute assignment is atomic and a model is never mutated, so a reader sees the old
    model or the new one, never a mix.
    """

    def __init__(self, model: CIDModel) -> None:
        self.model = model
        self.generation = 0

    def swap(self, model: CIDModel) -> None:
        self.model = model
        self.generation += 1
