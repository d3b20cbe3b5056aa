"""Distance fields by source cell: a small LRU in memory, optionally shared by the robots of a run on disk.

A distance field from a cell answers "the path from anywhere to this cell" by walking its moves, so one
field per task start gives the bid's first leg (robot -> start) for every robot position and every round
of the auction, and its second leg (start -> goal) by walking from the goal and reversing. A field costs
about one exact search (the whole map is swept), so this pays from the second question on.

Every robot of a run plans on the same map with the same radius, so its fields are identical: with a
directory (``btfleet run`` passes one through ``BTFLEET_FIELD_CACHE``) the first robot that needs a field
computes it and the others map the file (read-only, shared pages, no copy). Files are named by a hash
of the move table and the source cell, written to a temporary name and renamed, so a reader never sees
half a file; a robot computing one holds a ``.lock`` file, and ``prefetch`` lets each robot compute the
fields nobody else is computing first, so a burst of announcements is shared out over the fleet. The
cache only memoises a pure function of the map: results are the same with or without it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .search import SearchGrid

try:  # hashlib's own BLAKE2, without hashlib loading OpenSSL (libcrypto: 3.5 MB of a robot's resident set)
    from _blake2 import blake2b
except ImportError:  # an interpreter built without it
    from hashlib import blake2b

log = logging.getLogger("btfleet.robot.planning")

Cell = tuple[int, int]
#: Wait this long (wall s) for a field another robot is computing before computing it too.
WAIT_S = 5.0
#: A lock older than this (wall s) belongs to a robot that died while computing.
STALE_LOCK_S = 30.0
#: Cells converted and written at a time when publishing a field.
CHUNK = 1 << 16


@dataclass(frozen=True)
class Field:
    """Moves towards the source (int8 per padded cell, -1: none) and, when kept, distances (float32, cells)."""

    source: int
    moves: np.ndarray
    dist: np.ndarray | None = None

    def reaches(self, index: int) -> bool:
        return index == self.source or self.moves[index] >= 0


class FieldCache:
    """Fields of one ``SearchGrid`` by source cell: ``get``, ``prefetch``; ``keep`` fields in memory."""

    def __init__(self, grid: SearchGrid, directory: str | os.PathLike | None = None, keep: int = 8) -> None:
        self.grid = grid
        self.keep = max(keep, 1)
        self.dir = Path(directory) if directory else None
        self.key = blake2b(np.asarray(grid.shape).tobytes() + grid.okbits.tobytes(), digest_size=8).hexdigest()
        self._mem: dict[Cell, Field] = {}
        self.computed = 0
        self.loaded = 0
        if self.dir is not None:
            try:
                self.dir.mkdir(mode=0o700, parents=True, exist_ok=True)
            except OSError as exc:
                log.warning("field cache %s unusable (%s): fields stay in this process", self.dir, exc)
                self.dir = None

    def get(self, cell: Cell, *, with_dist: bool = False) -> Field:
        """The field from ``cell`` (a free cell of the grid): from memory, the directory, or computed."""
        f = self._mem.pop(cell, None)
        if f is None or (with_dist and f.dist is None):
            f = self._load(cell) or self._compute(cell, with_dist, wait=True)
        self._remember(cell, f)
        return f

    def peek(self, cell: Cell) -> Field | None:
        """The field from ``cell`` if this process holds it; never loads or computes.

        Only what this process asked for counts, never what other robots happen to have put on disk by
        now: which field a caller then uses (and so a path on ties) must not depend on timing.
        """
        f = self._mem.get(cell)
        if f is not None:
            self._remember(cell, f)
        return f

    def prefetch(self, cells: Iterable[Cell]) -> None:
        """Make the fields of ``cells`` ready on disk, computing first those no other robot is computing.

        It leaves this process's memory as it was, so what ``peek`` finds (and so every path) is the same
        with or without the shared directory, however the work was shared out.
        """
        if self.dir is None:
            return  # alone, the fields are computed when asked for, in the same order
        later = []
        for cell in dict.fromkeys(cells):
            if cell in self._mem or self._path(cell).exists():
                continue
            if not self._try_compute(cell):
                later.append(cell)
        for cell in later:
            if self._load(cell) is None:
                self._compute(cell, False, wait=True)

    # -- internals --------------------------------------------------------------------------

    def _remember(self, cell: Cell, f: Field) -> None:
        self._mem.pop(cell, None)
        self._mem[cell] = f  # most recently used last
        while len(self._mem) > self.keep:
            self._mem.pop(next(iter(self._mem)))

    def _path(self, cell: Cell) -> Path:
        return self.dir / f"{self.key}-{cell[0]}_{cell[1]}.field"

    def _load(self, cell: Cell) -> Field | None:
        if self.dir is None:
            return None
        path = self._path(cell)
        n = self.grid.n
        try:
            if path.stat().st_size != 5 * n:
                return None
            raw = np.memmap(path, dtype=np.uint8, mode="r")
        except (OSError, ValueError):
            return None
        self.loaded += 1
        raw = np.asarray(raw)  # a plain view: indexing a memmap one cell at a time is slow
        return Field(self.grid.index(*cell), raw[:n].view(np.int8), raw[n:].view(np.float32))

    def _try_compute(self, cell: Cell) -> bool:
        """Compute and publish the field unless another robot holds its lock; True when it is there now."""
        lock = self._path(cell).with_suffix(".lock")
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
        except FileExistsError:
            with contextlib.suppress(OSError):
                if time.time() - lock.stat().st_mtime > STALE_LOCK_S:
                    lock.unlink()
            return False
        except OSError:
            return False
        os.close(fd)
        try:
            if not self._path(cell).exists():
                self._publish(cell, self._sweep(cell))
            return True
        finally:
            with contextlib.suppress(OSError):
                lock.unlink()

    def _compute(self, cell: Cell, with_dist: bool, wait: bool) -> Field:
        if self.dir is not None:
            deadline = time.monotonic() + (WAIT_S if wait else 0.0)
            while True:
                if self._try_compute(cell) or time.monotonic() > deadline:
                    break
                time.sleep(0.005)  # another robot is computing it
                if (f := self._load(cell)) is not None:
                    return f
            if (f := self._load(cell)) is not None:
                return f
        dist, moves = self._sweep(cell)
        return Field(self.grid.index(*cell), moves, dist.astype(np.float32) if with_dist else None)

    def _sweep(self, cell: Cell) -> tuple[np.ndarray, np.ndarray]:
        self.computed += 1
        return self.grid.distance_field(cell)

    def _publish(self, cell: Cell, field: tuple[np.ndarray, np.ndarray]) -> None:
        dist, moves = field
        path = self._path(cell)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        try:
            with open(tmp, "wb") as fh:
                fh.write(memoryview(moves))  # no copies: a field is written as it is computed
                for lo in range(0, dist.size, CHUNK):  # float64 -> float32 a slice at a time
                    fh.write(memoryview(dist[lo : lo + CHUNK].astype(np.float32)))
            os.replace(tmp, path)
        except OSError as exc:
            log.warning("could not write field %s: %s", path, exc)
            with contextlib.suppress(OSError):
                tmp.unlink()
