"""Domain-free drawing: archive heatmaps (paper Fig. 8-9; for 3+ measures a grid of 2-D
max-projections) and figure saving (:mod:`.figures`).
The report commands (:mod:`sasgen.report`) read runs from MLflow and call these. Nothing here
imports :mod:`sasgen.domains`; the paper's table-top world (top-down figures, PyBullet replay
animations, the scene layout) is drawn by :mod:`sasgen.domains.tabletop`.
"""

from sasgen.viz.heatmap import (
    draw_projections,
    max_projection,
    objective_grid,
    projection_pairs,
    save_archive_heatmap,
)

__all__ = ["draw_projections", "max_projection", "objective_grid", "projection_pairs",
           "save_archive_heatmap"]
