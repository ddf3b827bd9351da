"""Plots: archive heatmaps (paper Fig. 8-9)."""

from sasgen.viz.heatmap import save_archive_heatmap

__all__ = ["save_archive_heatmap"]
