"""Summary statistics of the report: mean ± standard error, Welch t-tests, curve interpolation."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["holm", "interpolate_curve", "mean_se", "mean_se_curves", "welch"]


def mean_se(values: Sequence[float]) -> tuple[float, float, int]:
    """Mean, standard error of the mean (``std(ddof=1) / sqrt(n)``) and n of the finite values.

    The standard error is nan for fewer than two values; the mean is nan for none.
    """
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return math.nan, math.nan, 0
    se = float(np.std(x, ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return float(np.mean(x)), se, n


def welch(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """Welch's t-test (``scipy.stats.ttest_ind(equal_var=False)``), ``(t, p)``.

    nan when a sample has fewer than two finite values; ``t = ±inf, p = 0`` would come from two
    constant, different samples, and ``nan`` from two identical constant samples (SciPy's
    behaviour is kept).
    """
    from scipy import stats

    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size < 2 or b.size < 2:
        return math.nan, math.nan
    with np.errstate(all="ignore"):
        res = stats.ttest_ind(a, b, equal_var=False)
    return float(res.statistic), float(res.pvalue)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (nan entries stay nan and are not counted)."""
    p = np.asarray(pvalues, dtype=np.float64)
    out = np.full(p.shape, math.nan)
    idx = [i for i in range(p.size) if math.isfinite(p[i])]
    m = len(idx)
    running = 0.0
    for rank, i in enumerate(sorted(idx, key=lambda i: p[i])):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


def interpolate_curve(x: Sequence[float], y: Sequence[float], grid: np.ndarray) -> np.ndarray:
    """Linear interpolation of one run's curve onto ``grid``; nan outside the run's x range.

    Args:
        x: The run's evaluation counts (any order; duplicates keep the last y).
        y: Its metric values.
        grid: The common grid.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    out = np.full(grid.shape, math.nan)
    if x.size == 0:
        return out
    # Stable sort by x; for equal x keep the last logged value.
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    keep = np.append(x[1:] != x[:-1], True)
    x, y = x[keep], y[keep]
    inside = (grid >= x[0]) & (grid <= x[-1])
    out[inside] = np.interp(grid[inside], x, y)
    return out


def mean_se_curves(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pointwise mean, standard error and count over runs of ``(runs, grid)`` curves (nan-aware)."""
    curves = np.atleast_2d(np.asarray(curves, dtype=np.float64))
    n = np.sum(np.isfinite(curves), axis=0)
    with np.errstate(all="ignore"):
        mean = np.where(n > 0, np.nansum(curves, axis=0) / np.maximum(n, 1), math.nan)
        dev = np.where(np.isfinite(curves), curves - mean, 0.0)
        var = np.where(n > 1, np.sum(dev**2, axis=0) / np.maximum(n - 1, 1), math.nan)
        se = np.sqrt(var) / np.sqrt(np.maximum(n, 1))
    return mean, se, n
