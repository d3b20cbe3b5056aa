"""The CID store: one SQLite database per robot with its experience rows and its network.

A row is written when a task or virtual task finishes, is aborted or is transferred (seed 3.3.6):

* smart replace: a row whose start and goal both lie within ``tolerance`` metres of an existing
  row's replaces that row (it becomes the newest); otherwise the row is appended;
* the table is capped at ``max_rows``: the oldest rows go;
* rows written since the last training are "new"; the trainer asks for their share.

The weights of the robot's network live in the same file, so a restarted robot keeps what it
learned. The store is used from the robot's main thread only (SQLite connections are not
shared with the trainer thread, which receives arrays).
"""

from __future__ import annotations

import math
import sqlite3
from dataclasses import dataclass
from pathlib import Path

import numpy as np

KINDS = ("real", "virtual")
OUTCOMES = ("finished", "aborted", "transferred")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS cid_rows (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    xI REAL NOT NULL, yI REAL NOT NULL, xF REAL NOT NULL, yF REAL NOT NULL,
    np INTEGER NOT NULL, d REAL NOT NULL, B REAL NOT NULL, V REAL NOT NULL,
    TR TEXT NOT NULL DEFAULT '',
    dT REAL NOT NULL, dB REAL NOT NULL,
    kind TEXT NOT NULL CHECK (kind IN ('real', 'virtual')),
    outcome TEXT NOT NULL CHECK (outcome IN ('finished', 'aborted', 'transferred')),
    t REAL NOT NULL,
    trained INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE IF NOT EXISTS cid_model (
    slot TEXT PRIMARY KEY,
    arch TEXT NOT NULL,
    weights BLOB NOT NULL,
    t REAL NOT NULL,
    rows_used INTEGER NOT NULL
);
"""


@dataclass(frozen=True)
class Row:
    """One experience: where from and to, the path, the robot's state, what it cost."""

    xI: float
    yI: float
    xF: float
    yF: float
    np: int
    d: float
    B: float
    V: float
    dT: float
    dB: float
    kind: str = "real"
    outcome: str = "finished"
    t: float = 0.0
    TR: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"CID row: kind must be one of {KINDS}, got {self.kind!r}")
        if self.outcome not in OUTCOMES:
            raise ValueError(f"CID row: outcome must be one of {OUTCOMES}, got {self.outcome!r}")
        for name in ("xI", "yI", "xF", "yF", "d", "B", "V", "dT", "dB", "t"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"CID row: {name} must be finite, got {getattr(self, name)}")
        if self.np < 0 or self.d < 0:
            raise ValueError(f"CID row: np and d must be >= 0, got np={self.np} d={self.d}")


class CIDStore:
    """The SQLite file of one robot (``":memory:"`` for a throwaway store)."""

    def __init__(self, path: str | Path, *, max_rows: int = 10_000, tolerance: float = 0.5) -> None:
        if max_rows < 1 or tolerance < 0:
            raise ValueError(f"CID store: max_rows must be >= 1 and tolerance >= 0, got {max_rows}, {tolerance}")
        self.path = str(path)
        self.max_rows = max_rows
        self.tolerance = tolerance
        if self.path != ":memory:":
            Path(self.path).parent.mkdir(parents=True, exist_ok=True)
        try:
            self.db = sqlite3.connect(self.path)
            self.db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise ValueError(f"{self.path}: not a CID database ({exc})") from exc

    def close(self) -> None:
        self.db.close()

    # -- rows -------------------------------------------------------------------------------

    def add(self, row: Row) -> str:
        """Store ``row`` by smart replace; returns ``"replaced"`` or ``"appended"``."""
        tol = self.tolerance
        near = self.db.execute(
            "SELECT id, (xI-?)*(xI-?)+(yI-?)*(yI-?) + (xF-?)*(xF-?)+(yF-?)*(yF-?) AS dd FROM cid_rows "
            "WHERE (xI-?)*(xI-?)+(yI-?)*(yI-?) <= ? AND (xF-?)*(xF-?)+(yF-?)*(yF-?) <= ? ORDER BY dd, id LIMIT 1",
            (
                *[row.xI] * 2,
                *[row.yI] * 2,
                *[row.xF] * 2,
                *[row.yF] * 2,
                *[row.xI] * 2,
                *[row.yI] * 2,
                tol * tol,
                *[row.xF] * 2,
                *[row.yF] * 2,
                tol * tol,
            ),
        ).fetchone()
        with self.db:
            if near is not None:
                # Delete and insert, so the replacement is the newest row for capping.
                self.db.execute("DELETE FROM cid_rows WHERE id = ?", (near[0],))
            self.db.execute(
                "INSERT INTO cid_rows (xI, yI, xF, yF, np, d, B, V, TR, dT, dB, kind, outcome, t) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    row.xI,
                    row.yI,
                    row.xF,
                    row.yF,
                    int(row.np),
                    row.d,
                    row.B,
                    row.V,
                    ",".join(row.TR),
                    row.dT,
                    row.dB,
                    row.kind,
                    row.outcome,
                    row.t,
                ),
            )
            self.db.execute(
                "DELETE FROM cid_rows WHERE id NOT IN (SELECT id FROM cid_rows ORDER BY id DESC LIMIT ?)",
                (self.max_rows,),
            )
        return "replaced" if near is not None else "appended"

    def rows(self) -> list[Row]:
        """Every row, oldest first."""
        cur = self.db.execute(
            "SELECT xI, yI, xF, yF, np, d, B, V, dT, dB, kind, outcome, t, TR FROM cid_rows ORDER BY id"
        )
        return [Row(*r[:13], TR=tuple(x for x in r[13].split(",") if x)) for r in cur]

    def count(self) -> int:
        return self.db.execute("SELECT COUNT(*) FROM cid_rows").fetchone()[0]

    def new_count(self) -> int:
        """Rows written since the last training."""
        return self.db.execute("SELECT COUNT(*) FROM cid_rows WHERE trained = 0").fetchone()[0]

    def new_fraction(self) -> float:
        n = self.count()
        return self.new_count() / n if n else 0.0

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row ids, inputs (n, 4) = (d, np, B, V) and targets (n, 2) = (dT, dB), for training."""
        data = self.db.execute("SELECT id, d, np, B, V, dT, dB FROM cid_rows ORDER BY id").fetchall()
        a = np.array(data, dtype=np.float64).reshape(-1, 7)
        return a[:, 0].astype(np.int64), a[:, 1:5], a[:, 5:7]

    def mark_trained(self, ids: np.ndarray | list[int]) -> None:
        """The rows a finished training used are no longer new (rows added meanwhile stay new)."""
        with self.db:
            self.db.executemany("UPDATE cid_rows SET trained = 1 WHERE id = ?", [(int(i),) for i in ids])

    # -- the network ------------------------------------------------------------------------

    def save_weights(self, arch: str, weights: bytes, *, t: float = 0.0, rows_used: int = 0) -> None:
        with self.db:
            self.db.execute(
                "INSERT OR REPLACE INTO cid_model (slot, arch, weights, t, rows_used) VALUES ('current', ?, ?, ?, ?)",
                (arch, sqlite3.Binary(weights), t, rows_used),
            )

    def load_weights(self) -> tuple[str, bytes] | None:
        """The robot's own (arch, weights), or None before its first retraining."""
        got = self.db.execute("SELECT arch, weights FROM cid_model WHERE slot = 'current'").fetchone()
        return (got[0], bytes(got[1])) if got else None
