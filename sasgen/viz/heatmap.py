"""Final-archive heatmaps (paper Fig. 8-9) with pyribs' ``grid_archive_heatmap``."""

from __future__ import annotations

import os

from sasgen.viz.figures import new_figure, save_figure, wrap_title

__all__ = ["save_archive_heatmap"]


def save_archive_heatmap(
    archive,
    path: str | os.PathLike,
    *,
    title: str = "",
    measure_names: tuple[str, ...] = ("measure 0", "measure 1"),
    objective_name: str = "objective",
    vmin: float | None = None,
    vmax: float | None = None,
) -> str | None:
    """Saves a heatmap PNG of a 1-D or 2-D grid archive and returns its path (None, and
    nothing written, for an archive of more dims: a heatmap shows two at most).

    Args:
        archive: A 1-D or 2-D pyribs ``GridArchive``.
        path: PNG path.
        title: Figure title.
        measure_names: Axis labels.
        objective_name: Colour-bar label: what the objective is, with its unit
            (:func:`sasgen.domains.labels.objective_label` gives it per domain).
        vmin: Lower end of the colour scale (default: the archive's minimum).
        vmax: Upper end of the colour scale (default: the archive's maximum).
    """
    from ribs.visualize import grid_archive_heatmap

    dims = int(archive.measure_dim)
    if dims > 2:
        return None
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
