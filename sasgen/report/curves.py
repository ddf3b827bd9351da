"""QD-score vs evaluations curves: per-run histories on a common grid, mean ± SE per group.

The x axis is the number of real evaluations: the ``evals/total`` metric logged at the same step
as the plotted metric, or the metric's step itself when a run has no ``evals/total`` history (runs
that log their metrics with the evaluation count as the step). A group's curve is drawn only where
every run of the group that has a history covers the grid point, so its ``n`` holds along the
whole line; the CSV keeps the mean, SE and n of every grid point.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from sasgen.report.runs import BUILTIN_NAMES, Group, Names, metric_history
from sasgen.report.stats import interpolate_curve, mean_se_curves
from sasgen.viz.figures import new_figure, save_figure, wrap_title

__all__ = ["GroupCurve", "collect_curves", "curve_colors", "curves_frame", "curves_on_grid",
           "draw_curves", "full_coverage", "plot_curves"]

log = logging.getLogger("sasgen.report")


@dataclasses.dataclass
class GroupCurve:
    """One group's curves on its domain's grid.

    Attributes:
        domain: The domain.
        label: The group label.
        grid: Evaluation counts (shared by every group of the domain).
        runs: ``(runs, len(grid))`` interpolated metric values (nan outside a run's range).
        mean: Pointwise mean.
        se: Pointwise standard error (nan where fewer than two runs cover the point).
        n: Runs covering each point.
        runs_with_data: Runs of the group that have any history (the ``n`` the drawn line
            holds); None: every run of ``runs``.
    """

    domain: str
    label: str
    grid: np.ndarray
    runs: np.ndarray
    mean: np.ndarray
    se: np.ndarray
    n: np.ndarray
    runs_with_data: int | None = None

    @property
    def full_n(self) -> int:
        """Runs that the drawn line averages over (every run with a history)."""
        if self.runs_with_data is not None:
            return int(self.runs_with_data)
        return int(np.sum(np.any(np.isfinite(self.runs), axis=1))) if self.runs.size else 0


def full_coverage(curve: GroupCurve) -> np.ndarray:
    """Mask of the grid points where all :attr:`GroupCurve.full_n` runs contribute."""
    full = curve.full_n
    return (curve.n == full) & (full > 0) & np.isfinite(curve.mean)


def _series(client, run_id: str, metric: str, x_key: str) -> tuple[np.ndarray, np.ndarray]:
    ys = metric_history(client, run_id, metric)
    xs = metric_history(client, run_id, x_key)
    steps = sorted(set(ys) & set(xs))
    if not steps and ys and not xs:
        # No evaluation-count metric: the step is the evaluation count.
        log.warning("run %s has no %s history: using the step of %s as evaluations",
                    run_id, x_key, metric)
        steps = sorted(ys)
        return np.array(steps, dtype=np.float64), np.array([ys[s] for s in steps])
    return np.array([xs[s] for s in steps]), np.array([ys[s] for s in steps])


def collect_curves(
    client,
    groups: Sequence[Group],
    *,
    metric: str = "archive/qd_score",
    x_key: str = "evals/total",
    grid_points: int = 200,
) -> list[GroupCurve]:
    """Fetches each run's metric history and interpolates it onto a per-domain grid.

    The grid of a domain runs from 0 to the largest final ``x_key`` of its runs; a run only
    contributes inside its own logged range (no extrapolation).
    """
    series = {r.run_id: _series(client, r.run_id, metric, x_key)
              for g in groups for r in g.runs}
    return curves_on_grid(groups, series, grid_points=grid_points)


def curves_on_grid(
    groups: Sequence[Group],
    series: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    grid_points: int = 200,
) -> list[GroupCurve]:
    """Per-run ``(x, y)`` series (by run id) on a per-domain grid, mean ± SE per group.

    The grid of a domain runs from 0 to the largest x of its runs' series; a run only
    contributes inside its own range (no extrapolation). Used by :func:`collect_curves`
    (x = evaluations) and by :mod:`sasgen.report.time_to_target` (x = wall time).
    """
    out = []
    for domain in dict.fromkeys(g.domain for g in groups):
        in_domain = [g for g in groups if g.domain == domain]
        top = max((float(np.max(series[r.run_id][0])) for g in in_domain for r in g.runs
                   if series[r.run_id][0].size), default=0.0)
        grid = np.linspace(0.0, top, max(int(grid_points), 2))
        for g in in_domain:
            runs = np.stack([interpolate_curve(*series[r.run_id], grid) for r in g.runs])
            mean, se, n = mean_se_curves(runs)
            with_data = sum(1 for r in g.runs if series[r.run_id][0].size)
            out.append(GroupCurve(domain=domain, label=g.label, grid=grid, runs=runs,
                                  mean=mean, se=se, n=n, runs_with_data=with_data))
    return out


def curves_frame(curves: Sequence[GroupCurve], *, x: str = "evals") -> pd.DataFrame:
    """Long table ``domain, label, <x>, mean, se, n`` of the curves (the CSV); ``x`` names the
    grid (``evals``, or ``seconds`` for the wall-time curves)."""
    frames = [pd.DataFrame({"domain": c.domain, "label": c.label, x: c.grid,
                            "mean": c.mean, "se": c.se, "n": c.n}) for c in curves]
    if not frames:
        return pd.DataFrame(columns=["domain", "label", x, "mean", "se", "n"])
    return pd.concat(frames, ignore_index=True)


def curve_colors(curves: Sequence[GroupCurve]) -> dict[str, tuple]:
    """One ``tab10`` colour per group label, in order of first appearance."""
    import matplotlib

    tab10 = matplotlib.colormaps["tab10"]
    labels = list(dict.fromkeys(c.label for c in curves))
    return {lab: tab10(i % 10) for i, lab in enumerate(labels)}


def draw_curves(ax, curves: Sequence[GroupCurve], colors: Mapping[str, tuple], *,
                xlabel: str = "evaluations", ylabel: str = "QD-score", title: str = "",
                names: Names = BUILTIN_NAMES) -> None:
    """Draws one panel: mean line, end dot and ±1 SE band of each curve (see
    :func:`plot_curves`); the legend names each group by ``names``."""
    for c in curves:
        color = colors[c.label]
        ok = full_coverage(c)
        total = len(c.runs)
        n_text = f"n={c.full_n}" if c.full_n == total else f"n={c.full_n} of {total} runs"
        ax.plot(c.grid[ok], c.mean[ok], color=color, lw=1.8,
                label=f"{names.label(c.label)} ({n_text})")
        if ok.any():
            last = np.flatnonzero(ok)[-1]
            ax.plot(c.grid[last], c.mean[last], "o", color=color, ms=3.5)
        band = ok & np.isfinite(c.se)
        if band.any():
            ax.fill_between(c.grid[band], (c.mean - c.se)[band], (c.mean + c.se)[band],
                            color=color, alpha=0.25, lw=0)
    ax.set_title(wrap_title(title, 42))  # a panel is 4.6 in wide: ~42 characters at 12 pt
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.set_xlim(left=0)
    ax.legend(fontsize=7, loc="best")


def plot_curves(
    curves: Sequence[GroupCurve], path: str | os.PathLike, *, ylabel: str = "QD-score",
    title: str = "", names: Names = BUILTIN_NAMES,
) -> Path:
    """One panel per domain: mean line and ±1 SE band per group (paper-style curves), named
    by ``names`` (the report's, :meth:`~sasgen.report.runs.Names.of` its runs).

    A line is drawn only where all of its group's runs with a history cover the point (see
    :func:`full_coverage`) and ends with a dot where fewer runs remain; its legend entry gives
    that n (and the group's run count when some runs have no history).
    """
    domains = list(dict.fromkeys(c.domain for c in curves)) or [""]
    colors = curve_colors(curves)
    fig = new_figure(figsize=(4.6 * len(domains), 3.6))
    axes = fig.subplots(1, len(domains), squeeze=False)
    for ax, domain in zip(axes[0], domains):
        draw_curves(ax, [c for c in curves if c.domain == domain], colors, ylabel=ylabel,
                    title=names.domain(domain), names=names)
    if title:
        fig.suptitle("\n".join(textwrap.wrap(title, max(40, 60 * len(domains)))), fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)
