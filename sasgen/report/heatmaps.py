"""Grids of final-archive heatmaps (paper Fig. 8-9): algorithms x domains, one colour scale per domain.

The archives are read from the runs' ``archive/final_archive.parquet`` artifacts (pyribs
``ArchiveDataFrame``: the flat cell ``index`` and the ``objective`` of every elite); a cell's grid
position is ``numpy.unravel_index(index, dims)`` as in pyribs' ``GridArchive.int_to_grid_index``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from sasgen.report.tables import domain_of, label_of

__all__ = ["ArchivePanel", "archive_grid", "plot_heatmap_grid"]


@dataclasses.dataclass
class ArchivePanel:
    """One heatmap of the grid.

    Attributes:
        domain: Column of the grid.
        label: Row of the grid (the group label).
        archive: The run's final archive (ArchiveDataFrame as a pandas DataFrame).
        dims: Final-archive cells per measure.
        ranges: ``(low, high)`` per measure.
        objective_range: The domain's objective range.
        measure_names: Axis labels.
        caption: Text under the title (run, seed, QD-score).
    """

    domain: str
    label: str
    archive: pd.DataFrame
    dims: tuple[int, int]
    ranges: tuple[tuple[float, float], tuple[float, float]]
    objective_range: tuple[float, float]
    measure_names: tuple[str, str]
    caption: str = ""


def archive_grid(archive: pd.DataFrame, dims: Sequence[int]) -> np.ndarray:
    """Objective per cell, shape ``dims`` (nan where the archive has no elite)."""
    grid = np.full(tuple(int(d) for d in dims), math.nan)
    if len(archive):
        idx = np.unravel_index(archive["index"].to_numpy(dtype=np.int64), grid.shape)
        grid[idx] = archive["objective"].to_numpy(dtype=np.float64)
    return grid


def _scale(panels: Sequence[ArchivePanel], how: str) -> tuple[float, float]:
    if how == "range":
        return panels[0].objective_range
    if how != "data":
        raise ValueError(f"heatmap_scale must be 'range' or 'data', got {how!r}")
    values = np.concatenate([p.archive["objective"].to_numpy() for p in panels] or [np.empty(0)])
    if values.size == 0:
        return panels[0].objective_range
    lo, hi = float(values.min()), float(values.max())
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


def plot_heatmap_grid(
    panels: Sequence[ArchivePanel],
    path: str | os.PathLike,
    *,
    scale: str = "range",
    title: str = "",
    cmap: str = "magma",
) -> Path:
    """Saves a grid of heatmaps: one row per group label, one column per domain.

    Args:
        panels: The archives (missing (label, domain) pairs stay blank).
        path: PNG path.
        scale: Colour scale shared by each domain's column: ``range`` (objective range) or
            ``data`` (min/max of the column's archives).
        title: Figure title.
        cmap: Matplotlib colour map (the run heatmaps use ``magma``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    domains = list(dict.fromkeys(p.domain for p in panels))
    labels = list(dict.fromkeys(p.label for p in panels))
    fig, axes = plt.subplots(len(labels), len(domains), squeeze=False,
                             figsize=(4.2 * len(domains), 3.0 * len(labels) + 0.8),
                             layout="constrained")
    for c, domain in enumerate(domains):
        col = [p for p in panels if p.domain == domain]
        vmin, vmax = _scale(col, scale)
        mesh = None
        for r, label in enumerate(labels):
            ax = axes[r, c]
            hit = [p for p in col if p.label == label]
            if not hit:
                ax.set_axis_off()
                continue
            p = hit[0]
            grid = archive_grid(p.archive, p.dims)
            (x0, x1), (y0, y1) = p.ranges
            xe = np.linspace(x0, x1, p.dims[0] + 1)
            ye = np.linspace(y0, y1, p.dims[1] + 1)
            mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(grid.T), cmap=cmap,
                                 vmin=vmin, vmax=vmax, shading="flat")
            ax.set_facecolor("#f2f2f2")
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
            ax.set_title(f"{label_of(label)} — {domain_of(domain)}\n{p.caption}", fontsize=8)
            ax.set_xlabel(p.measure_names[0], fontsize=8)
            ax.set_ylabel(p.measure_names[1], fontsize=8)
            ax.tick_params(labelsize=7)
        if mesh is not None:
            cb = fig.colorbar(mesh, ax=list(axes[:, c]), location="bottom", shrink=0.8,
                              aspect=30, pad=0.02)
            cb.set_label("objective", fontsize=8)
            cb.ax.tick_params(labelsize=7)
    if title:
        fig.suptitle("\n".join(textwrap.wrap(title, max(40, 50 * len(domains)))), fontsize=11)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
