"""The scenario explorer's page model: which elites are rendered and what the page shows of each.

Everything here is pure (no simulation, no MLflow): :mod:`sasgen.inspect.explore` fetches the
run, replays the selected elites and fills the model; the page template draws it.

Selection (:func:`select_cells`): the ``top`` elites with the highest objective (the value the
search maximises, so the most challenging scenarios: slowest, or timed out) and, per block of
the downsample grid (the domain's ``downsample_dims`` over the final archive, the blocks from
which SAS / DSAS pick the scenarios they evaluate, paper Sec. 4), the block's highest-objective
elite. Ties go to the lower flat cell index, so the choice is deterministic.
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from sasgen.domains.base import EpisodeOutcome, Objective, Parameter
from sasgen.qd.downsample import block_index

__all__ = [
    "Selection",
    "block_dims",
    "cell_colors",
    "heatmap_view",
    "objective_label",
    "outcome_lines",
    "page_model",
    "replay_command",
    "scenario_params",
    "select_cells",
]

#: Human-readable label and unit of every final-archive measure (paper Sec. 5, App. D).


@dataclasses.dataclass(frozen=True)
class Selection:
    """One elite the explorer renders.

    Attributes:
        row: Its row in the archive data frame.
        index: Flat cell index.
        cell: Grid indices.
        reasons: Why it was chosen (``"top 1"``, ``"block 2,3"``; several when it is both).
    """

    row: int
    index: int
    cell: tuple[int, ...]
    reasons: tuple[str, ...]


def block_dims(downsample_dims: Sequence[int], final_dims: Sequence[int]) -> tuple[int, ...]:
    """The downsample grid over the final archive: the domain's first ``len(final_dims)`` dims.

    The collaboration domains' search archive adds three one-cell "which region" measures
    after the two final ones (App. D.2), so only the leading dims apply to the final archive.

    Raises:
        ValueError: When there are fewer downsample dims than final dims or one is < 1.
    """
    if len(downsample_dims) < len(final_dims):
        raise ValueError(f"downsample_dims {list(downsample_dims)} needs one entry per final "
                         f"archive dim {list(final_dims)}")
    out = tuple(int(d) for d in downsample_dims[: len(final_dims)])
    if any(d < 1 for d in out):
        raise ValueError(f"downsample_dims must be >= 1, got {list(downsample_dims)}")
    return out


def _grid(dims: Sequence[int]) -> Any:
    """The final archive's grid as :func:`~sasgen.qd.downsample.block_index` reads an archive."""
    dims = tuple(int(d) for d in dims)
    return types.SimpleNamespace(
        dims=dims,
        int_to_grid_index=lambda idx: np.stack(np.unravel_index(np.asarray(idx), dims), axis=1))


def select_cells(
    archive: pd.DataFrame,
    *,
    dims: Sequence[int],
    top: int,
    downsample_dims: Sequence[int] | None,
) -> list[Selection]:
    """The elites to pre-render: the ``top`` highest objectives, then one per downsample block.

    Args:
        archive: The final archive (pyribs ``ArchiveDataFrame`` columns ``index``,
            ``objective``).
        dims: Final-archive cells per measure.
        top: How many of the highest-objective elites (>= 0).
        downsample_dims: Downsample grid over the final archive (see :func:`block_dims`);
            None renders no block elites.

    Returns:
        The selections, top-ranked first (by rank), then the block elites in row-major block
        order; an elite chosen for both reasons appears once, with both reasons.

    Raises:
        ValueError: When ``top`` is negative.
    """
    if top < 0:
        raise ValueError(f"top must be >= 0, got {top}")
    if archive.empty:
        return []
    dims = tuple(int(d) for d in dims)
    index = archive["index"].to_numpy(dtype=np.int64)
    objective = archive["objective"].to_numpy(dtype=np.float64)
    # Highest objective first, ties by cell index.
    order = np.lexsort((index, -objective))
    reasons: dict[int, list[str]] = {}
    for rank, row in enumerate(order[:top], start=1):
        reasons.setdefault(int(row), []).append(f"top {rank}")
    if downsample_dims is not None:
        ddims = tuple(int(d) for d in downsample_dims)
        block = block_index(_grid(dims), index, ddims)
        seen: set[int] = set()
        for row in order[np.argsort(block[order], kind="stable")]:
            b = int(block[row])
            if b in seen:
                continue
            seen.add(b)
            label = ",".join(str(int(v)) for v in np.unravel_index(b, ddims))
            reasons.setdefault(int(row), []).append(f"block {label}")
    return [Selection(row=row, index=int(index[row]),
                      cell=tuple(int(v) for v in np.unravel_index(int(index[row]), dims)),
                      reasons=tuple(r)) for row, r in reasons.items()]


def objective_label(objective: Objective) -> dict[str, str]:
    """What the objective means (the domain's :class:`~sasgen.domains.Objective`): ``label``,
    ``unit`` and a one-line ``meaning``."""
    return {"label": objective.name, "unit": objective.unit, "meaning": objective.meaning}


def replay_command(run_id: str, cell: Sequence[int], *, tracking_uri: str | None = None) -> str:
    """The ``sasgen.inspect.replay`` command that re-simulates one cell's elite."""
    cmd = f"python -m sasgen.inspect.replay run_id={run_id} cell={','.join(map(str, cell))}"
    if tracking_uri and tracking_uri != "sqlite:///mlflow.db":
        cmd += f" tracking.uri={tracking_uri}"
    return cmd


def _param(name: str, unit: str, raw: float, simulated: float | None) -> dict[str, Any]:
    return {"name": name, "unit": unit, "raw": float(raw),
            "simulated": None if simulated is None else float(simulated)}


def scenario_params(
    theta: Sequence[Parameter], solution: Sequence[float],
    simulated: Sequence[float] | None = None,
) -> list[dict[str, Any]]:
    """The scenario parameters θ by name and unit (the domain's :attr:`~sasgen.domains.Domain.theta`),
    raw (as archived) and as simulated (``ScenarioResult.scenario``: after clipping or repair);
    entries the simulation ignores are left out.

    Args:
        theta: The domain's θ entries.
        solution: The raw solution.
        simulated: The solution actually simulated, if known.
    """
    raw = np.asarray(solution, dtype=np.float64)
    sim = None if simulated is None else np.asarray(simulated, dtype=np.float64)
    out = []
    for i, p in enumerate(theta[: len(raw)]):
        if p.used:
            s = None if sim is None or i >= len(sim) else float(sim[i])
            out.append({"name": p.name, "unit": p.unit, "raw": float(raw[i]), "simulated": s})
    return out


def outcome_lines(outcome: EpisodeOutcome) -> list[str]:
    """What happened in the replayed episode, headline first (the domain's
    :meth:`~sasgen.domains.Domain.outcome`)."""
    if outcome.status == "failed":
        return [f"replay failed: {outcome.text}"]
    return [outcome.text, *outcome.details]


def cell_colors(values: np.ndarray, *, vmin: float, vmax: float, cmap: str = "magma") -> list[str]:
    """Hex colours of objective values on a fixed scale (the report heatmaps' colour map)."""
    import matplotlib

    cm = matplotlib.colormaps[cmap]
    span = vmax - vmin if vmax > vmin else 1.0
    rgba = cm(np.clip((np.asarray(values, dtype=np.float64) - vmin) / span, 0.0, 1.0))
    return [matplotlib.colors.to_hex(c) for c in rgba]


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _json_safe(obj: Any) -> Any:
    """``obj`` with non-finite floats as None and tuples / arrays as lists (strict JSON)."""
    if isinstance(obj, Mapping):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _finite(float(obj))
    return obj


def heatmap_view(dims: Sequence[int], ranges: Sequence[Sequence[float]], labels: Sequence[str],
                 index: np.ndarray, objective: np.ndarray) -> tuple[dict[str, Any], np.ndarray,
                                                                     np.ndarray]:
    """The 2-D picture of a final archive of any measure count, as the report's heatmaps draw
    it (`docs/extending.md` §1): one or two measures as they are (one measure: a single row);
    three or more projected onto the first two, each square showing the best elite over the
    other measures (ties to the lower flat cell index), as in the report's max-projections.

    Args:
        dims: Final-archive cells per measure.
        ranges: ``(low, high)`` per measure.
        labels: Axis text per measure.
        index: Flat cell index per elite.
        objective: Objective per elite.

    Returns:
        ``(view, xy, shown)``: the view (``dims`` and ``ranges`` of its two axes, the second
        ``None`` for one measure, ``labels``, and ``projection``, the sentence that says what a
        square shows, or None), each elite's square ``(i, j)``, and whether it is the one drawn
        there.
    """
    dims = tuple(int(d) for d in dims)
    grid = (np.stack(np.unravel_index(index.astype(np.int64), dims), axis=1) if len(index)
            else np.zeros((0, len(dims)), np.int64))
    shown = np.ones(len(index), dtype=bool)
    if len(dims) == 1:
        xy = np.stack([grid[:, 0], np.zeros(len(index), np.int64)], axis=1)
        view = {"dims": [dims[0], 1], "ranges": [list(ranges[0]), None],
                "labels": [labels[0], ""], "projection": None}
        return view, xy, shown
    xy = grid[:, :2]
    projection = None
    if len(dims) > 2:
        best: dict[tuple[int, int], int] = {}
        for r in np.lexsort((index, -objective)):  # best objective first, ties by cell index
            best.setdefault((int(xy[r, 0]), int(xy[r, 1])), int(r))
        shown[:] = False
        shown[list(best.values())] = True
        others = ", ".join(labels[2:])
        projection = (f"{len(dims)} measures: the heatmap shows the first two; each square is "
                      f"the best elite over the others ({others}), as in the report's "
                      f"heatmaps. Every elite is in the cell list and the replay commands.")
    view = {"dims": list(dims[:2]), "ranges": [list(r) for r in ranges[:2]],
            "labels": list(labels[:2]), "projection": projection}
    return view, xy, shown


def page_model(
    archive: pd.DataFrame,
    *,
    run: Mapping[str, Any],
    dims: Sequence[int],
    ranges: Sequence[Sequence[float]],
    measure_names: Sequence[str],
    measure_labels: Sequence[str] | None = None,
    objective: Mapping[str, str],
    objective_range: Sequence[float],
    selections: Sequence[Selection],
    scenarios: Mapping[int, Mapping[str, Any]],
    tracking_uri: str | None = None,
    cmap: str = "magma",
) -> dict[str, Any]:
    """The JSON document the explorer page draws.

    Args:
        archive: The final archive.
        run: Run facts shown in the header (``run_id``, ``algo``, ``domain``, ``seed``, ...).
        dims: Final-archive cells per measure.
        ranges: ``(low, high)`` per measure.
        measure_names: Final-archive measure names.
        measure_labels: Their axis texts with units (the domain's :class:`~sasgen.domains.Measure`).
        objective: :func:`objective_label` of the domain.
        objective_range: The colour scale ``(min, max)``.
        selections: The rendered elites (:func:`select_cells`).
        scenarios: Per rendered flat index: ``params``, ``outcome``, ``check``, ``verdict``,
            ``images`` (keys into the page's image table) and ``info``.
        tracking_uri: Shown in the copy-able replay commands.
        cmap: Colour map of the heatmap.

    Returns:
        ``{"run", "archive", "cells", "scenarios", "counts"}``; ``cells`` lists every elite
        with its numbers, colour, replay command, whether it is rendered, and its square of the
        heatmap (``xy``, ``shown``: :func:`heatmap_view`, ``archive["view"]``).
    """
    run_id = str(run["run_id"])
    vmin, vmax = (float(v) for v in objective_range)
    index = archive["index"].to_numpy(dtype=np.int64)
    obj = archive["objective"].to_numpy(dtype=np.float64)
    mcols = sorted((c for c in archive.columns
                    if c.startswith("measures_") and c[9:].isdigit()), key=lambda c: int(c[9:]))
    meas = archive[mcols].to_numpy(dtype=np.float64)
    seeds = archive["seed"].to_numpy(dtype=np.int64) if "seed" in archive else np.zeros(len(obj),
                                                                                        np.int64)
    colors = cell_colors(obj, vmin=vmin, vmax=vmax, cmap=cmap)
    reasons = {s.index: list(s.reasons) for s in selections}
    labels = [f"{name}: {text}" for name, text in
              zip(measure_names, measure_labels or measure_names)]
    view, xy, shown = heatmap_view(dims, ranges, labels, index, obj)
    cells = []
    for r in range(len(archive)):
        cell = [int(v) for v in np.unravel_index(int(index[r]), tuple(dims))]
        cells.append({
            "index": int(index[r]), "cell": cell, "xy": [int(v) for v in xy[r]],
            "shown": bool(shown[r]), "objective": float(obj[r]),
            "measures": [float(v) for v in meas[r]], "seed": int(seeds[r]),
            "color": colors[r], "rendered": int(index[r]) in scenarios,
            "reasons": reasons.get(int(index[r]), []),
            "replay": replay_command(run_id, cell, tracking_uri=tracking_uri),
        })
    verdicts = [str(s.get("verdict")) for s in scenarios.values()]
    n_cells = int(np.prod([int(d) for d in dims]))
    from matplotlib import colormaps
    from matplotlib.colors import to_hex

    return _json_safe({
        "run": dict(run),
        "archive": {
            "dims": [int(d) for d in dims],
            "ranges": [[float(lo), float(hi)] for lo, hi in ranges],
            "measure_names": list(measure_names), "measure_labels": labels, "view": view,
            "objective": dict(objective), "vmin": vmin, "vmax": vmax,
            "colorbar": [to_hex(colormaps[cmap](x)) for x in np.linspace(0, 1, 11)],
            "elites": len(archive), "cells": n_cells,
            "coverage": len(archive) / n_cells if n_cells else 0.0,
            "objective_max": _finite(float(obj.max())) if len(obj) else None,
            "objective_mean": _finite(float(obj.mean())) if len(obj) else None,
        },
        "cells": cells,
        "scenarios": {str(k): dict(v) for k, v in scenarios.items()},
        "order": [s.index for s in selections if s.index in scenarios],
        "counts": {"rendered": len(scenarios), "exact": verdicts.count("exact"),
                   "mismatch": verdicts.count("mismatch"), "failed": verdicts.count("failed")},
    })
