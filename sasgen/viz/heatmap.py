"""Final-archive heatmaps (paper Fig. 8-9) with pyribs' ``grid_archive_heatmap``."""

from __future__ import annotations

import os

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
) -> str:
    """Saves a heatmap PNG of a 2-D grid archive and returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ribs.visualize import grid_archive_heatmap

    fig, ax = plt.subplots(figsize=(6, 4.5))
    grid_archive_heatmap(archive, ax=ax, vmin=vmin, vmax=vmax, cmap="magma", aspect="auto",
                         cbar_kwargs={"label": objective_name})
    ax.set_xlabel(measure_names[0])
    ax.set_ylabel(measure_names[1])
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return os.fspath(path)
