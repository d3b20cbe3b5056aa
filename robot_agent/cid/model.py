"""The CID network in torch, and its training with Adam (the only module that imports torch).

Architectures:

* ``paper``: the seed's 4-20-20-2 network with linear activations on raw inputs. Stacked linear
  layers are one linear map, so it cannot represent dT = d / (60 V); it is kept for comparison.
* ``default``: 4-32-32-2 with tanh on log-transformed, standardised inputs and outputs
  (see ``features``).

Training exports a :class:`~robot_agent.cid.inference.CIDModel`, which the robot evaluates with numpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from .features import accuracy, encode_inputs, encode_outputs
from .inference import ARCHS, CIDModel
from .synthetic import Dataset

SPECS = {
    "paper": {"hidden": (20, 20), "activation": "linear", "transform": "raw", "normalise": False, "lr": 1e-3},
    "default": {"hidden": (32, 32), "activation": "tanh", "transform": "log", "normalise": True, "lr": 3e-3},
}
_TORCH_ACT = {"linear": nn.Identity, "tanh": nn.Tanh, "relu": nn.ReLU}


@dataclass(frozen=True)
class EpochLog:
    epoch: int
    loss: float
    train_accuracy: float
    test_accuracy: float


def build(arch: str, activation: str | None = None, hidden: tuple[int, ...] | None = None) -> nn.Sequential:
    """A fresh network of architecture ``arch``."""
    if arch not in SPECS:
        raise ValueError(f"unknown CID architecture {arch!r} (expected one of {', '.join(ARCHS)})")
    spec = SPECS[arch]
    sizes = (4, *(hidden or spec["hidden"]), 2)
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(_TORCH_ACT[activation or spec["activation"]]())
    return nn.Sequential(*layers)


def to_torch(model: CIDModel) -> nn.Sequential:
    """A torch copy of an exported model (to fine-tune it)."""
    net = build(model.arch, model.activation, tuple(w.shape[0] for w in model.weights[:-1]))
    linears = [m for m in net if isinstance(m, nn.Linear)]
    with torch.no_grad():
        for lin, w, b in zip(linears, model.weights, model.biases, strict=True):
            lin.weight.copy_(torch.from_numpy(np.array(w)))
            lin.bias.copy_(torch.from_numpy(np.array(b)))
    return net


def export(net: nn.Sequential, arch: str, norms: dict[str, np.ndarray], meta: dict | None = None) -> CIDModel:
    """The numpy model of a trained torch network."""
    linears = [m for m in net if isinstance(m, nn.Linear)]
    spec = SPECS[arch]
    return CIDModel(
        arch=arch,
        activation=spec["activation"],
        transform=spec["transform"],
        weights=tuple(lin.weight.detach().numpy().astype(np.float64) for lin in linears),
        biases=tuple(lin.bias.detach().numpy().astype(np.float64) for lin in linears),
        x_mean=norms["x_mean"],
        x_std=norms["x_std"],
        y_mean=norms["y_mean"],
        y_std=norms["y_std"],
        meta=dict(meta or {}),
    )


def torch_forward(net: nn.Sequential, model: CIDModel, x: np.ndarray) -> np.ndarray:
    """Torch's prediction of (dT, dB) for raw inputs, through the same transforms (for checks)."""
    from .features import decode_outputs

    feats = (encode_inputs(x, model.transform) - model.x_mean) / model.x_std
    with torch.no_grad():
        z = net(torch.from_numpy(feats.astype(np.float32))).double().numpy()
    return decode_outputs(z * model.y_std + model.y_mean, model.transform)


def fit(
    train: Dataset,
    test: Dataset,
    *,
    arch: str = "default",
    seed: int = 0,
    init: CIDModel | None = None,
    max_epochs: int = 200,
    target_accuracy: float | None = 0.96,
    batch_size: int = 64,
    lr: float | None = None,
    on_epoch: Callable[[EpochLog], None] | None = None,
    threads: int = 1,
) -> tuple[CIDModel, list[EpochLog]]:
    """Train with Adam until the test accuracy reaches ``target_accuracy`` or ``max_epochs`` pass.

    With ``init`` the network starts from those weights and keeps their normalisation (a
    retraining); otherwise it starts fresh with normalisation taken from ``train``.
    Deterministic for a given seed and data (single-threaded CPU).
    """
    if len(train) == 0:
        raise ValueError("CID training needs at least one row")
    torch.set_num_threads(threads)
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    spec = SPECS[arch]
    if init is not None:
        if init.arch != arch:
            raise ValueError(f"cannot retrain a {init.arch!r} model as {arch!r}")
        net = to_torch(init)
        norms = {"x_mean": init.x_mean, "x_std": init.x_std, "y_mean": init.y_mean, "y_std": init.y_std}
    else:
        net = build(arch)
        norms = _norms(train, spec)
    fx = _features(train.x, spec, norms, "x")
    fy = _features(train.y, spec, norms, "y")
    opt = torch.optim.Adam(net.parameters(), lr=lr or spec["lr"])
    loss_fn = nn.MSELoss()
    history: list[EpochLog] = []
    model = export(net, arch, norms)
    for epoch in range(1, max_epochs + 1):
        order = torch.randperm(len(fx), generator=gen)
        total = 0.0
        net.train()
        for i in range(0, len(fx), batch_size):
            idx = order[i : i + batch_size]
            opt.zero_grad()
            loss = loss_fn(net(fx[idx]), fy[idx])
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        model = export(net, arch, norms, {"epochs": epoch, "seed": seed})
        log = EpochLog(
            epoch,
            total / len(fx),
            accuracy(model.predict_batch(train.x), train.y),
            accuracy(model.predict_batch(test.x), test.y) if len(test) else float("nan"),
        )
        history.append(log)
        if on_epoch:
            on_epoch(log)
        if target_accuracy is not None and len(test) and log.test_accuracy >= target_accuracy:
            break
    final = history[-1]
    meta = {"epochs": final.epoch, "seed": seed, "test_accuracy": final.test_accuracy, "loss": final.loss}
    return export(net, arch, norms, meta), history


def _norms(data: Dataset, spec: dict) -> dict[str, np.ndarray]:
    fx = encode_inputs(data.x, spec["transform"])
    fy = encode_outputs(data.y, spec["transform"])
    if not spec["normalise"]:
        return {"x_mean": np.zeros(4), "x_std": np.ones(4), "y_mean": np.zeros(2), "y_std": np.ones(2)}

    def std(a: np.ndarray) -> np.ndarray:
        s = a.std(axis=0)
        return np.where(s > 1e-9, s, 1.0)  # a constant input (np = 1 in synthetic data) stays as it is

    return {"x_mean": fx.mean(axis=0), "x_std": std(fx), "y_mean": fy.mean(axis=0), "y_std": std(fy)}


def _features(a: np.ndarray, spec: dict, norms: dict[str, np.ndarray], which: str) -> torch.Tensor:
    enc = encode_inputs(a, spec["transform"]) if which == "x" else encode_outputs(a, spec["transform"])
    out = (enc - norms[f"{which}_mean"]) / norms[f"{which}_std"]
    return torch.from_numpy(out.astype(np.float32))
