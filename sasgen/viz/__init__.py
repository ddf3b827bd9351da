"""Drawing: archive heatmaps (paper Fig. 8-9), top-down scenario figures, PyBullet replay
animations, and the shared layout of the scenes. The report commands (:mod:`sasgen.report`)
read runs from MLflow and call these.
"""

from sasgen.viz.heatmap import save_archive_heatmap

__all__ = ["save_archive_heatmap"]
