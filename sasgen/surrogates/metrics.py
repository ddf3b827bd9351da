"""Metrics of surrogate predictions against true values: their errors (paper Table 1, App. B.1).

One computation for both of its users: the per-iteration ``surrogate/...`` metrics of SAS / DSAS
(predictions of the scenarios about to be evaluated against their results) and the report's
cross-run table (:mod:`sasgen.report.surrogate_table`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["prediction_errors"]


def prediction_errors(
    predicted: np.ndarray,
    targets: np.ndarray,
    *,
    objective_norm: float,
    archive: Any,
    measure_names: Sequence[str],
) -> dict[str, float]:
    """Errors of predictions against targets, both ``[objective / N, m1, ..., mM]`` rows.

    Args:
        predicted: ``(n, 1 + M)`` model outputs.
        targets: ``(n, 1 + M)`` true values.
        objective_norm: N (objective MAE is reported as ``N · mean|Δ|``).
        archive: The final archive (pyribs ``GridArchive``, ``M`` dims) whose cells are compared.
        measure_names: Names of the ``M`` measures (keys ``mae_<name>``).

    Returns:
        ``mae_objective``, ``mae_<measure>`` per measure, ``cell_hit``, ``cell_manhattan``,
        ``n`` (test points) and ``n_finite`` (points with finite predicted measures).
    """
    pred = np.asarray(predicted, dtype=np.float64)
    true = np.asarray(targets, dtype=np.float64)
    if pred.shape != true.shape:
        raise ValueError(f"predictions {pred.shape} and targets {true.shape} differ in shape")
    if pred.ndim != 2 or pred.shape[1] < 1 + len(measure_names):
        raise ValueError(f"predictions {pred.shape} need 1 + {len(measure_names)} columns "
                         f"(objective + measures {list(measure_names)})")
    out = {"n": float(len(true)),
           "mae_objective": float(np.mean(np.abs(pred[:, 0] - true[:, 0])) * objective_norm)}
    for j, name in enumerate(measure_names):
        out[f"mae_{name}"] = float(np.mean(np.abs(pred[:, 1 + j] - true[:, 1 + j])))
    finite = np.all(np.isfinite(pred[:, 1:]), axis=1) & np.all(np.isfinite(true[:, 1:]), axis=1)
    out["n_finite"] = float(finite.sum())
    if finite.any():
        p_idx = np.asarray(archive.int_to_grid_index(archive.index_of(pred[finite, 1:])))
        t_idx = np.asarray(archive.int_to_grid_index(archive.index_of(true[finite, 1:])))
        out["cell_hit"] = float(np.mean(np.all(p_idx == t_idx, axis=1)))
        out["cell_manhattan"] = float(np.mean(np.abs(p_idx - t_idx).sum(axis=1)))
    else:
        out["cell_hit"] = out["cell_manhattan"] = float("nan")
    return out
