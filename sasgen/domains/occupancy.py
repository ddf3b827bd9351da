"""Occupancy grids of trajectories, the targets of the occupancy network (paper App. B).

Shared by teleoperation (`docs/domains.md` §3.6, one robot grid) and collaboration (§4.10, human and
robot grids).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["GRID_SIZE", "occupancy_grid"]

GRID_SIZE = 32


def occupancy_grid(
    xy: np.ndarray,
    lo: Sequence[float],
    hi: Sequence[float],
    size: int = GRID_SIZE,
) -> np.ndarray:
    """Normalised visit counts of 2-D samples on a ``size × size`` grid (`docs/domains.md` §3.6).

    Cell index per axis ``i = int(clip((size·(p − lo) + 1e-9) / (hi − lo), 0, size − 1))``
    (samples outside the box land in the border cells); ``grid[i_x, i_y] += 1`` per sample;
    the grid is divided by the number of samples, so it sums to 1.

    Args:
        xy: Samples, shape ``(T, 2)`` (x, y per tick), ``T ≥ 1``.
        lo: ``(x_lo, y_lo)`` of the bounding box.
        hi: ``(x_hi, y_hi)`` of the bounding box.
        size: Cells per axis.

    Returns:
        ``(size, size)`` float64 grid indexed ``[i_x, i_y]``.
    """
    xy = np.asarray(xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"xy must have shape (T, 2), got {xy.shape}")
    if xy.shape[0] == 0:
        raise ValueError("occupancy_grid needs at least one sample")
    lo_a = np.asarray(lo, dtype=np.float64)
    hi_a = np.asarray(hi, dtype=np.float64)
    scaled = (size * (xy - lo_a) + 1e-9) / (hi_a - lo_a)
    # int() truncates towards zero; after clipping to [0, size-1] this equals floor.
    idx = np.clip(scaled, 0, size - 1).astype(np.int64)
    grid = np.zeros((size, size), dtype=np.float64)
    np.add.at(grid, (idx[:, 0], idx[:, 1]), 1.0)
    grid /= xy.shape[0]
    return grid
