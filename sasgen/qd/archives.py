"""Archive construction and archive metrics (`docs/algorithms.md` §6.1, §8).

Two archives per run (the paper's two-archive scheme): the *search* archive (CMA-MAE soft
archive, learning rate 0.1, threshold_min 0, regularized objective; 5-D for collaboration) that
drives the emitters, and the *final* archive (plain elitist, raw objective, 2-D) on which every
reported metric is computed.
"""

from __future__ import annotations

import math

import numpy as np
from ribs.archives import GridArchive

from sasgen.domains.base import ArchiveSpec

__all__ = ["make_archive", "make_scheduler_archive", "archive_metrics", "FINAL_EXTRA_FIELDS"]

#: Extra per-elite fields of the final archive: the evaluation seed (needed to replay the
#: stochastic human exactly) and the regularized objective the search archive saw.
FINAL_EXTRA_FIELDS = {"seed": ((), np.int64), "search_objective": ((), np.float64)}


def make_archive(
    spec: ArchiveSpec, *, solution_dim: int, seed: int, extra_fields: dict | None = None
) -> GridArchive:
    """Builds a pyribs GridArchive for ``spec`` with every setting explicit."""
    kwargs = {}
    if spec.learning_rate is not None:
        kwargs = {"learning_rate": spec.learning_rate, "threshold_min": spec.threshold_min}
    return GridArchive(
        solution_dim=solution_dim,
        dims=list(spec.dims),
        ranges=[tuple(r) for r in spec.ranges],
        qd_score_offset=0.0,
        seed=int(seed),
        dtype=np.float64,
        extra_fields=extra_fields,
        **kwargs,
    )


def make_scheduler_archive(spec: ArchiveSpec, *, solution_dim: int, seed: int) -> GridArchive:
    """The search archive (CMA-MAE thresholds) handed to a pyribs Scheduler."""
    return make_archive(spec, solution_dim=solution_dim, seed=seed)


def archive_metrics(
    archive: GridArchive, *, prefix: str, objective_range: tuple[float, float]
) -> dict[str, float]:
    """Namespaced archive metrics (`docs/algorithms.md` §8).

    QD-score uses offset 0 (sum of objectives of the elites). ``qd_score_per_cell_range`` is
    the paper's normalized QD-score, QD / (cells * (max_obj - min_obj)), as its figures show it;
    it is not pyribs' ``norm_qd_score`` (QD / cells), hence the name.
    """
    stats = archive.stats
    lo, hi = objective_range
    cells = archive.cells
    metrics = {
        f"{prefix}/qd_score": float(stats.qd_score),
        f"{prefix}/qd_score_per_cell_range": float(stats.qd_score) / (cells * (hi - lo)),
        f"{prefix}/coverage": float(stats.coverage),
        f"{prefix}/num_elites": float(stats.num_elites),
    }
    metrics[f"{prefix}/obj_max"] = math.nan if stats.obj_max is None else float(stats.obj_max)
    metrics[f"{prefix}/obj_mean"] = math.nan if stats.obj_mean is None else float(stats.obj_mean)
    return metrics
