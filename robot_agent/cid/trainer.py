"""Retraining while docked (seed 3.3.6): train a copy of the network on a worker thread, swap it in.

On every recharge check the robot calls :meth:`Trainer.on_recharge`. If more than
``threshold`` (20 %) of the stored rows are new since the last training, a copy of the current
network is fine-tuned on all rows on a worker thread. The main loop calls
:meth:`Trainer.swap_if_ready` at a point of its choosing; ``wait=True`` (on undocking, in
lockstep runs) joins the thread first, so the swap happens at the same step in every run.

Torch is imported on the worker thread only, so a robot that never retrains never loads it.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

import numpy as np

from .inference import CIDModel, ModelSlot, packaged
from .store import CIDStore

log = logging.getLogger(__name__)


def load_model(store: CIDStore, arch: str = "default", synthetic: str = "words") -> CIDModel:
    """The robot's own network from its database, else the packaged initial weights of ``arch`` (trained
    with the synthetic battery rule ``synthetic``)."""
    saved = store.load_weights()
    if saved is not None and saved[0] == arch:
        try:
            return CIDModel.from_bytes(saved[1], f"{store.path} (cid_model)")
        except ValueError as exc:
            log.warning("ignoring unreadable CID weights in %s: %s", store.path, exc)
    return packaged(arch, synthetic)


@dataclass(frozen=True)
class TrainingReport:
    """What one retraining did."""

    rows: int
    epochs: int
    test_mae_before: tuple[float, float]
    test_mae_after: tuple[float, float]
    test_accuracy: float


class Trainer:
    """Owns the retraining thread of one robot."""

    def __init__(
        self,
        slot: ModelSlot,
        store: CIDStore,
        *,
        threshold: float = 0.2,
        min_rows: int = 20,
        max_epochs: int = 100,
        seed: int = 0,
    ) -> None:
        self.slot = slot
        self.store = store
        self.threshold = threshold
        self.min_rows = min_rows
        self.max_epochs = max_epochs
        self.seed = seed
        self._thread: threading.Thread | None = None
        self._result: tuple[CIDModel, np.ndarray, TrainingReport] | None = None
        self._lock = threading.Lock()
        self.last_error: str = ""
        self.last_report: TrainingReport | None = None
        self.trainings = 0

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def should_train(self) -> bool:
        """More than ``threshold`` of at least ``min_rows`` rows are new since the last training."""
        return self.store.count() >= self.min_rows and self.store.new_fraction() > self.threshold

    def on_recharge(self) -> bool:
        """The recharge check: start a retraining if one is due; returns whether it started."""
        if self.busy or self._result is not None or not self.should_train():
            return False
        ids, x, y = self.store.snapshot()
        seed = self.seed + self.trainings
        self._thread = threading.Thread(
            target=self._train, args=(self.slot.model, ids, x, y, seed), name="cid-trainer", daemon=True
        )
        self._thread.start()
        return True

    def join(self, timeout: float) -> None:
        """Wait up to ``timeout`` wall seconds for the retraining under way, if any."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)

    def swap_if_ready(self, *, wait: bool = False, timeout: float | None = None) -> bool:
        """Swap the retrained network in if it is done (``wait``: join the thread first)."""
        thread = self._thread
        if wait and thread is not None:
            thread.join(timeout)
        with self._lock:
            result, self._result = self._result, None
        if result is None:
            return False
        model, ids, report = result
        self.slot.swap(model)
        self.store.save_weights(model.arch, model.to_bytes(), rows_used=len(ids))
        self.store.mark_trained(ids)
        self.last_report = report
        self.trainings += 1
        self._thread = None
        return True

    def _train(self, init: CIDModel, ids: np.ndarray, x: np.ndarray, y: np.ndarray, seed: int) -> None:
        try:
            from . import model as cid_model  # torch, on this thread only
            from .features import accuracy
            from .synthetic import Dataset

            data = Dataset(x, y)
            train, test = data.split(0.8, seed) if len(data) >= 10 else (data, Dataset(x[:0], y[:0]))
            check = test if len(test) else train
            before = _mae(init.predict_batch(check.x), check.y)
            new, history = cid_model.fit(
                train, test, arch=init.arch, seed=seed, init=init, max_epochs=self.max_epochs, target_accuracy=0.96
            )
            pred = new.predict_batch(check.x)
            report = TrainingReport(len(data), len(history), before, _mae(pred, check.y), accuracy(pred, check.y))
            with self._lock:
                self._result = (new, ids, report)
        except Exception as exc:  # the trainer thread must never take the robot down
            log.exception("CID retraining failed")
            self.last_error = f"{type(exc).__name__}: {exc}"


def _mae(pred: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    err = np.abs(pred - y).mean(axis=0)
    return float(err[0]), float(err[1])
