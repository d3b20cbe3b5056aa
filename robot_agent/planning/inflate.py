"""Inflation: grow obstacles by the robot radius plus a margin, so the robot can be planned as a point."""

from __future__ import annotations

import math

import numpy as np


def disk_offsets(radius_cells: float) -> list[tuple[int, int]]:
    """Cell offsets (drow, dcol) whose centres lie within ``radius_cells`` of the origin cell's centre."""
    r = math.floor(radius_cells + 1e-9)
    return [
        (dr, dc) for dr in range(-r, r + 1) for dc in range(-r, r + 1) if dr * dr + dc * dc <= radius_cells**2 + 1e-9
    ]


def inflate(blocked: np.ndarray, radius_cells: float) -> np.ndarray:
    """Every cell within ``radius_cells`` (centre to centre) of a blocked cell becomes blocked.

    Done as one horizontal run-dilation per row offset (2r+1 passes over the grid), not one
    shift per disk cell.
    """
    if radius_cells <= 0:
        return blocked.copy()
    r = math.floor(radius_cells + 1e-9)
    h, w = blocked.shape
    # cs[:, j] = number of blocked cells in columns < j (padded by r on both sides).
    padded = np.zeros((h, w + 2 * r), dtype=np.int32)
    padded[:, r : r + w] = blocked
    cs = np.zeros((h, w + 2 * r + 1), dtype=np.int32)
    np.cumsum(padded, axis=1, out=cs[:, 1:])
    out = np.zeros_like(blocked)
    for dr in range(-r, r + 1):
        half = math.floor(math.sqrt(max(radius_cells**2 - dr * dr, 0.0)) + 1e-9)
        cols = np.arange(w) + r
        run = (cs[:, cols + half + 1] - cs[:, cols - half]) > 0  # any blocked in [c-half, c+half] of this row
        # Row i of the output takes row i - dr of the dilated input.
        if dr >= 0:
            out[dr:, :] |= run[: h - dr, :] if dr else run
        else:
            out[:dr, :] |= run[-dr:, :]
    return out
