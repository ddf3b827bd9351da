"""QD-score vs evaluations curves: per-run histories on a common grid, mean ± SE per group."""

from __future__ import annotations

import dataclasses
import os
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from sasgen.report.runs import Group, metric_history
from sasgen.report.stats import interpolate_curve, mean_se_curves
from sasgen.report.tables import domain_of, label_of

__all__ = ["GroupCurve", "collect_curves", "curves_frame", "plot_curves"]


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
    """

    domain: str
    label: str
    grid: np.ndarray
    runs: np.ndarray
    mean: np.ndarray
    se: np.ndarray
    n: np.ndarray


def _series(client, run_id: str, metric: str, x_key: str) -> tuple[np.ndarray, np.ndarray]:
    ys = metric_history(client, run_id, metric)
    xs = metric_history(client, run_id, x_key)
    steps = sorted(set(ys) & set(xs))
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
    out = []
    for domain in dict.fromkeys(g.domain for g in groups):
        in_domain = [g for g in groups if g.domain == domain]
        top = max((float(np.max(series[r.run_id][0])) for g in in_domain for r in g.runs
                   if series[r.run_id][0].size), default=0.0)
        grid = np.linspace(0.0, top, max(int(grid_points), 2))
        for g in in_domain:
            runs = np.stack([interpolate_curve(*series[r.run_id], grid) for r in g.runs])
            mean, se, n = mean_se_curves(runs)
            out.append(GroupCurve(domain=domain, label=g.label, grid=grid, runs=runs,
                                  mean=mean, se=se, n=n))
    return out


def curves_frame(curves: Sequence[GroupCurve]) -> pd.DataFrame:
    """Long table ``domain, label, evals, mean, se, n`` of the curves (the CSV)."""
    frames = [pd.DataFrame({"domain": c.domain, "label": c.label, "evals": c.grid,
                            "mean": c.mean, "se": c.se, "n": c.n}) for c in curves]
    if not frames:
        return pd.DataFrame(columns=["domain", "label", "evals", "mean", "se", "n"])
    return pd.concat(frames, ignore_index=True)


def plot_curves(
    curves: Sequence[GroupCurve], path: str | os.PathLike, *, ylabel: str = "QD-score",
    title: str = "",
) -> Path:
    """One panel per domain: mean line and ±1 SE band per group (paper-style curves)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    domains = list(dict.fromkeys(c.domain for c in curves)) or [""]
    labels = list(dict.fromkeys(c.label for c in curves))
    colors = {lab: plt.get_cmap("tab10")(i % 10) for i, lab in enumerate(labels)}
    fig, axes = plt.subplots(1, len(domains), figsize=(4.6 * len(domains), 3.6), squeeze=False)
    for ax, domain in zip(axes[0], domains):
        for c in (c for c in curves if c.domain == domain):
            color = colors[c.label]
            ok = np.isfinite(c.mean)
            ax.plot(c.grid[ok], c.mean[ok], color=color, lw=1.8,
                    label=f"{label_of(c.label)} (n={int(np.max(c.n)) if c.n.size else 0})")
            band = ok & np.isfinite(c.se)
            if band.any():
                ax.fill_between(c.grid[band], (c.mean - c.se)[band], (c.mean + c.se)[band],
                                color=color, alpha=0.25, lw=0)
        ax.set_title(domain_of(domain))
        ax.set_xlabel("evaluations")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0)
        ax.legend(fontsize=7, loc="best")
    if title:
        fig.suptitle("\n".join(textwrap.wrap(title, max(40, 60 * len(domains)))), fontsize=11)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
