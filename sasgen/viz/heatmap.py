"""Final-archive heatmaps (paper Fig. 8-9) with pyribs' ``grid_archive_heatmap``, and, for an
archive of three measures or more, a lower-triangular grid of its 2-D max-projections.

A heatmap shows one or two measures. For ``n >= 3`` measures, :func:`draw_projections` draws
one panel per pair of measures ``(i, j)``, ``i < j``: the best objective over the other
dimensions (:func:`max_projection`), measure ``i`` across and ``j`` up, at row ``j - 1`` and
column ``i`` of an ``(n - 1) x (n - 1)`` grid, all on one colour scale. The panels of a column
share their x measure and those of a row their y measure, so only the bottom row and the left
column carry axis labels.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence

import numpy as np

from sasgen.viz.figures import new_figure, save_figure, wrap_title

__all__ = ["draw_projections", "max_projection", "objective_grid", "projection_pairs",
           "save_archive_heatmap"]

#: Colour of an empty cell in the projection panels (as in the report's heatmaps).
EMPTY_CELL = "#f2f2f2"


def objective_grid(archive) -> np.ndarray:
    """Objective per cell of a pyribs ``GridArchive``, shape ``archive.dims`` (nan where the
    archive has no elite); a cell is ``numpy.unravel_index(index, dims)`` as in pyribs'
    ``GridArchive.int_to_grid_index``."""
    data = archive.data(["index", "objective"])
    grid = np.full(tuple(int(d) for d in archive.dims), math.nan)
    index = np.asarray(data["index"], dtype=np.int64)
    if index.size:
        grid[np.unravel_index(index, grid.shape)] = np.asarray(data["objective"], np.float64)
    return grid


def projection_pairs(n: int) -> list[tuple[int, int]]:
    """The measure pairs ``(i, j)``, ``i < j``, that :func:`draw_projections` draws for ``n``
    measures: ``n (n - 1) / 2`` of them."""
    return list(itertools.combinations(range(n), 2))


def max_projection(grid: np.ndarray, i: int, j: int) -> np.ndarray:
    """The best objective of each ``(i, j)`` cell over every other dimension of ``grid``.

    Args:
        grid: Objective per cell (:func:`objective_grid`), nan for an empty cell.
        i: The measure of the result's first axis.
        j: The measure of its second axis (``j != i``).

    Returns:
        Shape ``(grid.shape[i], grid.shape[j])``: the max over the other axes, nan where all
        their cells are empty.
    """
    if i == j or not (0 <= i < grid.ndim and 0 <= j < grid.ndim):
        raise ValueError(f"max_projection: need two distinct axes of a {grid.ndim}-D grid, "
                         f"got ({i}, {j})")
    moved = np.moveaxis(np.asarray(grid, dtype=np.float64), (i, j), (0, 1))
    flat = moved.reshape(moved.shape[0], moved.shape[1], -1)
    return np.fmax.reduce(flat, axis=2)  # fmax skips nan: nan only where every cell is


def draw_projections(
    container,
    grid: np.ndarray,
    ranges: Sequence[Sequence[float]],
    *,
    measure_names: Sequence[str],
    objective_name: str = "objective",
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str = "magma",
    fontsize: float | None = None,
) -> list:
    """Draws the lower-triangular grid of max-projections of an archive of 3+ measures.

    Args:
        container: A matplotlib ``Figure`` or ``SubFigure`` to draw into.
        grid: Objective per cell (:func:`objective_grid`), one axis per measure.
        ranges: ``(low, high)`` per measure.
        measure_names: Axis labels, one per measure (the domain's names and units).
        objective_name: Colour-bar label: the objective and its unit.
        vmin: Lower end of the shared colour scale (default: the grid's minimum).
        vmax: Upper end (default: the grid's maximum).
        cmap: Matplotlib colour map.
        fontsize: Size of the labels (default: matplotlib's).

    Returns:
        The panels' axes, in :func:`projection_pairs` order (not the colour bar's).
    """
    n = grid.ndim
    if n < 3:
        raise ValueError(f"draw_projections: an archive of {n} measure(s) is a plain heatmap")
    if len(measure_names) < n or len(ranges) < n:
        raise ValueError(f"draw_projections: {n} measures, {len(measure_names)} names and "
                         f"{len(ranges)} ranges")
    finite = grid[np.isfinite(grid)]
    lo = vmin if vmin is not None else (float(finite.min()) if finite.size else 0.0)
    hi = vmax if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    gs = container.add_gridspec(n - 1, n - 1)
    axes, mesh = [], None
    for i, j in projection_pairs(n):
        ax = container.add_subplot(gs[j - 1, i])
        ax.set_facecolor(EMPTY_CELL)
        x = np.linspace(float(ranges[i][0]), float(ranges[i][1]), grid.shape[i] + 1)
        y = np.linspace(float(ranges[j][0]), float(ranges[j][1]), grid.shape[j] + 1)
        mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(max_projection(grid, i, j).T),
                             cmap=cmap, vmin=lo, vmax=hi)
        ax.set_xlim(x[0], x[-1])
        ax.set_ylim(y[0], y[-1])
        if j == n - 1:
            ax.set_xlabel(measure_names[i], fontsize=fontsize)
        else:
            ax.tick_params(labelbottom=False)
        if i == 0:
            ax.set_ylabel(measure_names[j], fontsize=fontsize)
        else:
            ax.tick_params(labelleft=False)
        if fontsize is not None:
            ax.tick_params(labelsize=fontsize - 1)
        axes.append(ax)
    cb = container.colorbar(mesh, ax=axes, shrink=0.8, aspect=30)
    cb.set_label(f"best {objective_name}", fontsize=fontsize)
    if fontsize is not None:
        cb.ax.tick_params(labelsize=fontsize - 1)
    return axes


def save_archive_heatmap(
    archive,
    path: str | os.PathLike,
    *,
    title: str = "",
    measure_names: tuple[str, ...] = ("measure 0", "measure 1"),
    objective_name: str = "objective",
    vmin: float | None = None,
    vmax: float | None = None,
) -> str:
    """Saves a heatmap PNG of a grid archive and returns its path: pyribs' heatmap of a 1-D or
    2-D archive, the grid of max-projections (:func:`draw_projections`) of one of 3+ measures.

    Args:
        archive: A pyribs ``GridArchive``.
        path: PNG path.
        title: Figure title.
        measure_names: Axis labels, one per measure.
        objective_name: Colour-bar label: what the objective is, with its unit
            (:func:`sasgen.domains.labels.objective_label` gives it per domain).
        vmin: Lower end of the colour scale (default: the archive's minimum).
        vmax: Upper end of the colour scale (default: the archive's maximum).
    """
    dims = int(archive.measure_dim)
    if dims > 2:
        names = tuple(measure_names) + tuple(f"measure {k}" for k in
                                             range(len(measure_names), dims))
        fig = new_figure(figsize=(2.8 * (dims - 1) + 1.6, 2.6 * (dims - 1) + 0.8),
                         layout="constrained")
        draw_projections(fig, objective_grid(archive),
                         list(zip(archive.lower_bounds, archive.upper_bounds)),
                         measure_names=names, objective_name=objective_name, vmin=vmin,
                         vmax=vmax)
        fig.suptitle(wrap_title(title, 30 * (dims - 1)))
        return os.fspath(save_figure(fig, path))
    from ribs.visualize import grid_archive_heatmap

    fig = new_figure(figsize=(6, 4.5) if dims == 2 else (6, 2.4))
    ax = fig.add_subplot()
    grid_archive_heatmap(archive, ax=ax, vmin=vmin, vmax=vmax, cmap="magma", aspect="auto",
                         cbar_kwargs={"label": objective_name})
    ax.set_xlabel(measure_names[0])
    if dims == 2:
        ax.set_ylabel(measure_names[1])
    ax.set_title(wrap_title(title, 60))
    fig.tight_layout()
    return os.fspath(save_figure(fig, path))
