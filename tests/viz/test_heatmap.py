"""A run's final-archive heatmap (:mod:`sasgen.viz.heatmap`): 200 dpi, the objective's label on
its colour bar."""

from __future__ import annotations

import numpy as np
from PIL import Image

from sasgen.viz.figures import FIGURE_DPI


def test_run_heatmap_is_200_dpi_and_takes_the_label(tmp_path, monkeypatch):
    from ribs.archives import GridArchive

    from sasgen.viz import heatmap as viz

    arch = GridArchive(solution_dim=1, dims=[4, 3], ranges=[(0, 1), (0, 1)])
    arch.add(np.zeros((2, 1)), np.array([1.0, 9.0]), np.array([[0.9, 0.1], [0.1, 0.7]]))
    figs = []
    orig = viz.save_figure
    monkeypatch.setattr(viz, "save_figure",
                        lambda fig, path, **kw: figs.append(fig) or orig(fig, path, **kw))
    label = "time to reach the goal (s; 10 = never reached)"
    path = viz.save_archive_heatmap(arch, tmp_path / "run.png", objective_name=label,
                                    vmin=0, vmax=10)
    bars = [ax.get_ylabel() for ax in figs[0].axes if ax.get_label() == "<colorbar>"]
    assert bars == [label]
    with Image.open(path) as im:
        assert min(im.info["dpi"]) >= FIGURE_DPI - 0.5
