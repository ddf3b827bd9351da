"""Grids of final-archive heatmaps (paper Fig. 8-9): algorithms x domains, one colour scale per domain.

A domain of one or two measures gets pyribs' heatmap per run; one of three or more gets the
lower-triangular grid of its 2-D max-projections (:func:`sasgen.viz.heatmap.draw_projections`),
so that a grid holding such a domain draws each (algorithm, domain) cell as a sub-figure.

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

from sasgen.report.runs import BUILTIN_NAMES, Group, Names
from sasgen.viz.figures import new_figure, save_figure
from sasgen.viz.heatmap import draw_projections

__all__ = ["ArchivePanel", "archive_grid", "empty_grid_archive", "heatmap_run_of",
           "plot_heatmap_grid"]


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
        measure_names: Axis labels, one per measure.
        caption: Text under the title (run, seed, QD-score).
        objective_label: Colour-bar label: the objective and its unit.
    """

    domain: str
    label: str
    archive: pd.DataFrame
    dims: tuple[int, ...]
    ranges: tuple[tuple[float, float], ...]
    objective_range: tuple[float, float]
    measure_names: tuple[str, ...]
    caption: str = ""
    objective_label: str = "objective"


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


def empty_grid_archive(dims: Sequence[int], ranges: Sequence[Sequence[float]]):
    """An empty pyribs ``GridArchive`` with the final archive's grid (to draw data frames on)."""
    from ribs.archives import GridArchive

    return GridArchive(solution_dim=1, dims=[int(d) for d in dims],
                       ranges=[(float(lo), float(hi)) for lo, hi in ranges])


def plot_heatmap_grid(
    panels: Sequence[ArchivePanel],
    path: str | os.PathLike,
    *,
    scale: str = "range",
    title: str = "",
    cmap: str = "magma",
    names: Names = BUILTIN_NAMES,
) -> Path:
    """Saves a grid of heatmaps: one row per group label, one column per domain.

    Each panel is drawn by pyribs' ``grid_archive_heatmap`` (as the run heatmaps are) from the
    archived data frame; each column has one colour bar labelled with the domain's objective and
    unit (``ArchivePanel.objective_label``). When a panel's archive has 3+ measures, every cell
    is a sub-figure with its own colour bar (on its column's scale): the grid of max-projections
    for such an archive, the heatmap for the others (:func:`_plot_subfigures`).

    Args:
        panels: The archives (missing (label, domain) pairs stay blank).
        path: PNG path.
        scale: Colour scale shared by each domain's column: ``range`` (objective range) or
            ``data`` (min/max of the column's archives).
        title: Figure title.
        cmap: Matplotlib colour map (the run heatmaps use ``magma``).
        names: The report's names of algorithms and domains (the panels' titles).

    Raises:
        ValueError: On an unknown ``scale`` or no panels.
    """
    if not panels:
        raise ValueError("no heatmap panels to draw")
    domains = list(dict.fromkeys(p.domain for p in panels))
    labels = list(dict.fromkeys(p.label for p in panels))
    if any(len(p.dims) > 2 for p in panels):
        return _plot_subfigures(panels, domains, labels, path, scale=scale, title=title,
                                cmap=cmap, names=names)
    row_h = 3.0 if any(len(p.dims) == 2 for p in panels) else 1.8  # 1-D: a strip per run
    fig = new_figure(figsize=(4.2 * len(domains), row_h * len(labels) + 0.9),
                     layout="constrained")
    axes = fig.subplots(len(labels), len(domains), squeeze=False)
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
            mesh = _draw_heatmap(ax, hit[0], vmin=vmin, vmax=vmax, cmap=cmap)
            ax.set_title(f"{names.label(label)} — {names.domain(domain)}\n{hit[0].caption}",
                         fontsize=8)
        if mesh is not None:
            cb = fig.colorbar(mesh, ax=list(axes[:, c]), location="bottom", shrink=0.8,
                              aspect=30, pad=0.02)
            cb.set_label(col[0].objective_label, fontsize=8)
            cb.ax.tick_params(labelsize=7)
    if title:
        fig.suptitle("\n".join(textwrap.wrap(title, max(40, 50 * len(domains)))), fontsize=11)
    return save_figure(fig, path)


def _draw_heatmap(ax, p: ArchivePanel, *, vmin: float, vmax: float, cmap: str):
    """pyribs' heatmap of a 1-D or 2-D panel on ``ax``; returns its mesh (for a colour bar)."""
    from ribs.archives import ArchiveDataFrame
    from ribs.visualize import grid_archive_heatmap

    ax.set_facecolor("#f2f2f2")
    grid_archive_heatmap(empty_grid_archive(p.dims, p.ranges), ax=ax,
                         df=ArchiveDataFrame(p.archive[["index", "objective"]]),
                         cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto", cbar=None)
    mesh = ax.collections[-1]
    ax.set_xlabel(p.measure_names[0], fontsize=8)
    if len(p.dims) == 2:
        ax.set_ylabel(p.measure_names[1], fontsize=8)
    ax.tick_params(labelsize=7)
    return mesh


def _plot_subfigures(panels: Sequence[ArchivePanel], domains: list[str], labels: list[str],
                     path: str | os.PathLike, *, scale: str, title: str, cmap: str,
                     names: Names) -> Path:
    """:func:`plot_heatmap_grid` when an archive has 3+ measures: one sub-figure per (label,
    domain) cell, the max-projections of such an archive, the heatmap of the others."""
    n = max(len(p.dims) for p in panels)
    cell_w, cell_h = 2.4 * (n - 1) + 1.4, 2.2 * (n - 1) + 1.0
    fig = new_figure(figsize=(cell_w * len(domains), cell_h * len(labels) + 0.6),
                     layout="constrained")
    subs = fig.subfigures(len(labels), len(domains), squeeze=False)
    for c, domain in enumerate(domains):
        col = [p for p in panels if p.domain == domain]
        vmin, vmax = _scale(col, scale)
        for r, label in enumerate(labels):
            sub = subs[r, c]
            hit = [p for p in col if p.label == label]
            if not hit:
                continue
            p = hit[0]
            sub.suptitle(f"{names.label(label)} — {names.domain(domain)}\n{p.caption}",
                         fontsize=8)
            if len(p.dims) > 2:
                draw_projections(sub, archive_grid(p.archive, p.dims), p.ranges,
                                 measure_names=p.measure_names, objective_name=p.objective_label,
                                 vmin=vmin, vmax=vmax, cmap=cmap, fontsize=8)
                continue
            ax = sub.add_subplot()
            mesh = _draw_heatmap(ax, p, vmin=vmin, vmax=vmax, cmap=cmap)
            cb = sub.colorbar(mesh, ax=ax, location="bottom", shrink=0.8, aspect=30, pad=0.02)
            cb.set_label(p.objective_label, fontsize=8)
            cb.ax.tick_params(labelsize=7)
    if title:
        fig.suptitle("\n".join(textwrap.wrap(title, max(40, 40 * n * len(domains)))),
                     fontsize=11)
    return save_figure(fig, path)


def heatmap_run_of(group: Group, how: str):
    """The run whose archive stands for ``group`` in the heatmap grid (``heatmap_run``)."""
    if how == "first_seed":
        return group.runs[0]
    if how == "best":
        return max(group.runs, key=lambda r: (np.nan_to_num(r.final("archive/qd_score"),
                                                            nan=-np.inf), -r.seed))
    raise ValueError(f"heatmap_run must be 'first_seed' or 'best', got {how!r}")
