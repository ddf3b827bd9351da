"""Final-archive pictures of archives that are not 2-D.

Three or more measures: a lower-triangular grid of 2-D max-projections
(:func:`sasgen.viz.heatmap.draw_projections`), in the run's heatmap and in the report's grid;
one measure: pyribs' 1-D heatmap, in the report too. The 2-D pictures keep their code path
(``tests/report/test_report_build.py`` draws them).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from report_support import png_is_nontrivial

from sasgen.report.heatmaps import ArchivePanel, archive_grid, plot_heatmap_grid
from sasgen.viz import (
    draw_projections,
    max_projection,
    objective_grid,
    projection_pairs,
    save_archive_heatmap,
)
from sasgen.viz.figures import new_figure

DIMS = (4, 3, 5)
RANGES = ((0.0, 1.0), (0.0, 3.0), (-1.0, 1.0))
NAMES = ("length (m)", "mean x (m)", "mean y (m)")
#: Elites of a 3-measure archive: grid cell -> objective.
ELITES = {(0, 0, 0): 1.0, (0, 0, 4): 5.0, (0, 2, 1): 2.0, (3, 1, 1): 7.0, (3, 1, 2): 3.0,
          (1, 2, 4): 4.0}


def _centre(cell) -> list[float]:
    return [lo + (k + 0.5) * (hi - lo) / d for k, d, (lo, hi) in zip(cell, DIMS, RANGES)]


def _archive():
    from ribs.archives import GridArchive

    archive = GridArchive(solution_dim=2, dims=list(DIMS), ranges=list(RANGES), seed=0)
    cells = list(ELITES)
    archive.add(np.zeros((len(cells), 2)), np.array([ELITES[c] for c in cells]),
                np.array([_centre(c) for c in cells]))
    return archive


def _expected(i: int, j: int) -> np.ndarray:
    """The max over the collapsed axis, cell by cell from ``ELITES`` (nan where none)."""
    out = np.full((DIMS[i], DIMS[j]), math.nan)
    for cell, obj in ELITES.items():
        a, b = cell[i], cell[j]
        out[a, b] = obj if math.isnan(out[a, b]) else max(out[a, b], obj)
    return out


def test_objective_grid_holds_the_elites():
    grid = objective_grid(_archive())
    assert grid.shape == DIMS and np.isfinite(grid).sum() == len(ELITES)
    for cell, obj in ELITES.items():
        assert grid[cell] == obj
    df = _archive().data(["index", "objective"], return_type="pandas")
    np.testing.assert_array_equal(archive_grid(df, DIMS), grid)  # the report's reading


@pytest.mark.parametrize("i, j", [(0, 1), (0, 2), (1, 2), (2, 0)])
def test_projection_is_the_max_over_the_collapsed_axis(i, j):
    got = max_projection(objective_grid(_archive()), i, j)
    np.testing.assert_array_equal(got, _expected(i, j))  # nan where the column is empty
    assert np.isnan(got).any()


def test_projection_by_hand():
    proj = max_projection(objective_grid(_archive()), 0, 1)  # over mean y
    assert proj[0, 0] == 5.0 and proj[3, 1] == 7.0 and proj[0, 2] == 2.0
    assert np.isnan(proj[2, 0]) and np.isnan(proj[1, 0])


def test_projection_of_a_2d_grid_is_the_grid():
    grid = np.array([[1.0, math.nan], [3.0, 4.0]])
    np.testing.assert_array_equal(max_projection(grid, 0, 1), grid)
    np.testing.assert_array_equal(max_projection(grid, 1, 0), grid.T)
    with pytest.raises(ValueError, match="two distinct axes"):
        max_projection(grid, 1, 1)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_projection_grid_has_one_panel_per_pair(n):
    rng = np.random.default_rng(n)
    grid = rng.uniform(0, 1, (3,) * n)
    grid[rng.uniform(size=grid.shape) < 0.5] = math.nan
    names = [f"m{k} (u{k})" for k in range(n)]
    fig = new_figure(figsize=(6, 6), layout="constrained")
    axes = draw_projections(fig, grid, [(0.0, 1.0)] * n, measure_names=names,
                            objective_name="time (s)", vmin=0.0, vmax=1.0)
    assert len(axes) == len(projection_pairs(n)) == math.comb(n, 2)
    assert len(fig.axes) == math.comb(n, 2) + 1  # and one shared colour bar
    assert fig.axes[-1].get_ylabel() == "best time (s)"
    # the lower triangle: x measure i in column i, y measure j in row j - 1
    for ax, (i, j) in zip(axes, projection_pairs(n)):
        spec = ax.get_subplotspec()
        assert (spec.rowspan.start, spec.colspan.start) == (j - 1, i)
        assert ax.collections[0].get_clim() == (0.0, 1.0)
    xlabels = {ax.get_xlabel() for ax in axes} - {""}
    ylabels = {ax.get_ylabel() for ax in axes} - {""}
    assert xlabels == set(names[:-1]) and ylabels == set(names[1:])


def test_projection_grid_refuses_a_flat_archive():
    fig = new_figure(figsize=(4, 4))
    with pytest.raises(ValueError, match="plain heatmap"):
        draw_projections(fig, np.zeros((3, 3)), [(0, 1)] * 2, measure_names=("a", "b"))


def test_run_heatmap_of_three_measures(tmp_path):
    path = save_archive_heatmap(_archive(), tmp_path / "final_archive.png", title="three",
                                measure_names=NAMES, objective_name="score", vmin=0, vmax=8)
    assert path == str(tmp_path / "final_archive.png")
    assert png_is_nontrivial(tmp_path / "final_archive.png")


def _panel(archive, domain: str, label: str, names) -> ArchivePanel:
    return ArchivePanel(domain=domain, label=label,
                        archive=archive.data(["index", "objective"], return_type="pandas"),
                        dims=tuple(int(d) for d in archive.dims),
                        ranges=tuple(zip(archive.lower_bounds, archive.upper_bounds)),
                        objective_range=(0.0, 8.0), measure_names=tuple(names),
                        caption="seed 1", objective_label="score")


def test_report_grid_of_three_measures_and_mixed(tmp_path):
    from ribs.archives import GridArchive

    flat = GridArchive(solution_dim=2, dims=[5, 4], ranges=[(0, 1), (0, 1)], seed=0)
    flat.add(np.zeros((3, 2)), np.array([1.0, 2.0, 3.0]), np.array([[0.1, 0.1], [0.5, 0.5],
                                                                      [0.9, 0.2]]))
    three = [_panel(_archive(), "three", label, NAMES) for label in ("random", "sas")]
    two = [_panel(flat, "teleop", label, ("a (m)", "b (m)")) for label in ("random", "sas")]
    for panels, name in ((three, "three.png"), (three + two, "mixed.png")):
        for scale in ("range", "data"):
            path = plot_heatmap_grid(panels, tmp_path / name, scale=scale, title="t")
            assert png_is_nontrivial(path)


def test_report_grid_of_one_measure(tmp_path):
    from ribs.archives import GridArchive

    archive = GridArchive(solution_dim=2, dims=[6], ranges=[(0, 1)], seed=0)
    archive.add(np.zeros((3, 2)), np.array([1.0, 5.0, 3.0]), np.array([[0.1], [0.5], [0.9]]))
    panels = [_panel(archive, "one", label, ("length (m)",)) for label in ("random", "sas")]
    path = plot_heatmap_grid(panels, tmp_path / "one.png", title="one")
    assert png_is_nontrivial(path)
