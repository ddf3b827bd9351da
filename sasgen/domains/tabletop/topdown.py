"""Top-down replay figure (paper Fig. 5, Fig. 10): tables, regions, goals, robot and human paths."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from sasgen.domains.tabletop.layout import (
    BASE_POSITION,
    GOAL_HALF,
    MAIN_TABLE,
    SIDE_TABLE,
    WORKSPACE_PLATES,
    Box,
)
from sasgen.viz.figures import new_figure, save_figure

__all__ = ["path_segments", "plot_topdown", "time_mark_step"]

#: Consecutive EE samples farther apart than this are a teleport (collab reset / replan flip),
#: drawn as a gap instead of a line.
TELEPORT_JUMP = 0.05

_NICE_STEPS = (0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0)


def time_mark_step(duration: float, marks: int = 8) -> float:
    """A round time step giving about ``marks`` time marks over ``duration`` seconds."""
    target = max(duration, 1e-9) / max(marks, 1)
    return next((s for s in _NICE_STEPS if s >= target), _NICE_STEPS[-1])


def path_segments(xy: np.ndarray, *, jump: float = TELEPORT_JUMP) -> list[np.ndarray]:
    """Splits a ``(T, 2)`` path at teleport jumps into continuous pieces."""
    xy = np.asarray(xy, dtype=np.float64)
    return [xy[i] for i in _indexed_segments(xy, jump=jump) if len(i)]


def _time_marks(ax, t: np.ndarray, xy: np.ndarray, step: float, color, fmt: str) -> None:
    if len(t) == 0:
        return
    marks = np.arange(step, float(t[-1]) + 1e-9, step)
    labelled: list[np.ndarray] = []
    for m in marks:
        i = int(np.searchsorted(t, m - 1e-9))
        if i >= len(t):
            break
        ax.plot(*xy[i], "o", ms=3.5, color=color, mec="white", mew=0.5, zorder=6)
        # While an agent stands still (waiting, working) its marks pile up: label the first.
        if any(np.linalg.norm(xy[i] - p) < 0.015 for p in labelled):
            continue
        labelled.append(xy[i])
        ax.annotate(fmt.format(m), xy[i], xytext=(3, 3), textcoords="offset points",
                    fontsize=6, color=color, zorder=7)


def _rect(ax, bounds, **kwargs):
    from matplotlib.patches import Rectangle

    x0, x1, y0, y1 = bounds
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, **kwargs))


def plot_topdown(
    trajectories: Mapping[str, np.ndarray],
    path: str | os.PathLike,
    *,
    regions: Sequence[Box],
    title: str = "",
    goal_labels: Sequence[str] | None = None,
    outcome: str = "",
) -> Path:
    """Saves the top-down figure of one replayed scenario.

    Args:
        trajectories: The domain's ``record=True`` trajectories: ``t``, ``robot_ee`` (T, 3),
            ``goals`` (G, 3); optional ``human`` (T, 3) (collaboration) and ``waypoints``
            (K, 3) (teleop).
        path: PNG path.
        regions: The goal placement regions to draw (the domain's).
        title: Figure title.
        goal_labels: One label per goal (default ``G1``, ``G2``, ...).
        outcome: How the episode ended (e.g. ``reached the goal at 4.35 s``), shown as the
            title's first line.
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    t = np.asarray(trajectories["t"], dtype=np.float64)
    ee = np.asarray(trajectories["robot_ee"], dtype=np.float64)[:, :2]
    goals = np.asarray(trajectories["goals"], dtype=np.float64)[:, :2]
    human = trajectories.get("human")
    human = None if human is None else np.asarray(human, dtype=np.float64)[:, :2]
    waypoints = trajectories.get("waypoints")
    labels = list(goal_labels) if goal_labels else None
    labels = labels or [f"G{i + 1}" for i in range(len(goals))]

    fig = new_figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot()
    for table in (MAIN_TABLE, SIDE_TABLE):
        _rect(ax, table.xy_bounds, facecolor="#e9dcc6", edgecolor="#8c7455", lw=1.2, zorder=0)
    for plate in WORKSPACE_PLATES:
        _rect(ax, plate.xy_bounds, facecolor="#cfe0f3", edgecolor="none", alpha=0.8, zorder=1)
    for region in regions:
        _rect(ax, region.xy_bounds, fill=False, edgecolor="#2b6cb0", lw=1.0, ls="--", zorder=2)
        x0, _, _, y1 = region.xy_bounds
        ax.annotate(f"{region.name}", (x0, y1), xytext=(2, 2), textcoords="offset points",
                    fontsize=7, color="#2b6cb0")
    ax.plot(BASE_POSITION[0], BASE_POSITION[1], "ks", ms=7, zorder=5, label="robot base")

    duration = float(t[-1]) if len(t) else 0.0
    step = time_mark_step(duration)
    if len(ee):
        norm = Normalize(0.0, max(duration, 1e-9))
        for seg in _indexed_segments(ee):
            pts = ee[seg]
            if len(pts) > 1:
                lc = LineCollection(np.stack([pts[:-1], pts[1:]], axis=1), cmap="viridis",
                                    norm=norm, lw=2.0, zorder=4)
                lc.set_array(t[seg][:-1])
                ax.add_collection(lc)
        sm = ScalarMappable(norm=norm, cmap="viridis")
        fig.colorbar(sm, ax=ax, shrink=0.7, pad=0.02).set_label("robot EE time (s)", fontsize=8)
        ax.plot(*ee[0], "o", color="#1b7837", ms=6, zorder=6, label="robot EE start")
        _time_marks(ax, t, ee, step, "#333333", "{:g}s")
    if human is not None and len(human):
        for seg in path_segments(human):
            ax.plot(seg[:, 0], seg[:, 1], color="#7b3294", lw=1.6, alpha=0.9, zorder=4)
        ax.plot([], [], color="#7b3294", lw=1.6, label="human path")
        ax.plot(*human[0], "o", color="#7b3294", ms=6, zorder=6, label="human start")
        _time_marks(ax, t, human, step, "#7b3294", "{:g}s")
    if waypoints is not None and len(waypoints):
        w = np.asarray(waypoints, dtype=np.float64)
        ax.plot(w[:, 0], w[:, 1], ":", color="#d95f02", lw=1.0, marker="x", ms=5, zorder=5,
                label="user waypoints")
    colors = matplotlib.colormaps["Set1"]
    for i, (g, lab) in enumerate(zip(goals, labels)):
        _rect(ax, (g[0] - GOAL_HALF, g[0] + GOAL_HALF, g[1] - GOAL_HALF, g[1] + GOAL_HALF),
              facecolor=colors(i % 9), edgecolor="black", lw=0.8, alpha=0.85, zorder=5)
        # Alternate labels above / below so that neighbouring goals stay readable.
        above = i % 2 == 0
        ax.annotate(lab, (g[0], g[1] + (GOAL_HALF if above else -GOAL_HALF)),
                    xytext=(0, 3 if above else -3), textcoords="offset points", ha="center",
                    va="bottom" if above else "top", fontsize=7, weight="bold", zorder=7)

    pts = [ee, goals, np.array([[BASE_POSITION[0], BASE_POSITION[1]]])]
    pts += [np.array([[r.xy_bounds[0], r.xy_bounds[2]], [r.xy_bounds[1], r.xy_bounds[3]]])
            for r in regions]
    if human is not None:
        pts.append(human)
    allp = np.concatenate([p for p in pts if len(p)])
    lo, hi = allp.min(axis=0) - 0.06, allp.max(axis=0) + 0.06
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="best", framealpha=0.85)
    lines = textwrap.wrap(title, 90)
    if outcome:
        lines.insert(0, f"Outcome: {outcome}")
    ax.set_title("\n".join(lines), fontsize=8)
    ax.text(0.01, 0.01, f"time marks every {step:g} s", transform=ax.transAxes, fontsize=6,
            color="#555555")
    fig.tight_layout()
    return save_figure(fig, path)


def _indexed_segments(xy: np.ndarray, *, jump: float = TELEPORT_JUMP) -> list[np.ndarray]:
    """Index arrays of the continuous pieces of a path (see :func:`path_segments`)."""
    if len(xy) < 2:
        return [np.arange(len(xy))]
    gaps = np.flatnonzero(np.linalg.norm(np.diff(xy, axis=0), axis=1) > jump) + 1
    return np.split(np.arange(len(xy)), gaps)
