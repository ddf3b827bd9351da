"""Honest reports: budgets are never pooled silently, curves hold their n, figures are 200 dpi,
and objective labels carry meaning and unit (the backend: ``tests/viz/test_figures.py``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from report_support import compose_config

from sasgen.domains import build_domain
from sasgen.report import curves as curves_mod
from sasgen.report import heatmaps as heatmaps_mod
from sasgen.report.curves import GroupCurve, collect_curves, full_coverage, plot_curves
from sasgen.report.heatmaps import ArchivePanel, plot_heatmap_grid
from sasgen.report.runs import Group, RunRecord, group_runs, mixed_budget_warnings
from sasgen.report.tables import (
    budget_text,
    incomparable_pairs,
    qd_markdown,
    qd_table,
    significance_markdown,
    significance_table,
)
from sasgen.viz.figures import FIGURE_DPI


def _run(algo, seed, qd, *, budget=None, evals=100.0, domain="teleop"):
    params = {"domain.final_archive.dims": "[25, 100]", "domain.objective_range": "[0.0, 10.0]"}
    if budget is not None:
        params["budget"] = str(budget)
    return RunRecord(run_id=f"{algo}{budget}s{seed}xxxxxxxx", experiment_id="0", name="",
                     algo=algo, domain=domain, seed=seed, params=params,
                     metrics={"archive/qd_score": qd, "archive/coverage": 0.1,
                              "archive/obj_max": 10.0, "archive/num_elites": 5.0,
                              "evals/total": evals},
                     tags={}, label=algo)


def _quickstart_and_sweep():
    """The issue's case: one 600-evaluation quickstart run beside 300-evaluation sweep runs."""
    return [_run("cma_mae", 1, 900.0, budget=600, evals=600.0),
            _run("cma_mae", 1, 400.0, budget=300, evals=300.0),
            _run("cma_mae", 2, 420.0, budget=300, evals=300.0),
            _run("random", 1, 300.0, budget=300, evals=300.0),
            _run("random", 2, 310.0, budget=300, evals=300.0)]


# ------------------------------------------------------------------------------------ budgets


def test_budget_comes_from_the_param_else_the_final_evaluations():
    assert _run("a", 1, 0.0, budget=600).budget == 600
    assert _run("a", 1, 0.0, evals=240.0).budget == 240
    assert _run("a", 1, 0.0, evals=math.nan).budget is None


def test_different_budgets_are_separate_groups_and_the_warning_names_the_runs():
    runs = _quickstart_and_sweep()
    groups = group_runs(runs)
    assert [(g.label, g.budget, g.seeds) for g in groups] == [
        ("cma_mae (budget=300)", 300, [1, 2]), ("cma_mae (budget=600)", 600, [1]),
        ("random (budget=300)", 300, [1, 2])]
    qd = qd_table(groups)
    # Nothing pooled: the 300-evaluation mean is the mean of the two 300-evaluation runs.
    assert qd["qd_mean"].tolist() == [410.0, 900.0, 305.0]
    assert qd["budget"].tolist() == ["300", "600", "300"]
    (warning,) = mixed_budget_warnings(runs)
    assert warning.startswith("teleop/cma_mae: runs with different budgets, reported as separate")
    assert "budget 300: cma_mae3 (seed 1), cma_mae3 (seed 2); budget 600: cma_mae6 (seed 1)" \
        in warning
    md = qd_markdown(qd, experiment="x", warnings=[warning])
    assert f"> **Warning:** {warning}" in md


def test_one_budget_keeps_plain_labels_and_gives_no_warning():
    runs = [r for r in _quickstart_and_sweep() if r.budget == 300]
    assert [g.label for g in group_runs(runs)] == ["cma_mae", "random"]
    assert mixed_budget_warnings(runs) == []


def test_group_by_labels_get_the_budget_inside_the_brackets():
    runs = _quickstart_and_sweep()
    for r in runs:
        r.label = f"{r.algo} (reg_coeff=1.0)"
    labels = [g.label for g in group_runs(runs)]
    assert labels[:2] == ["cma_mae (reg_coeff=1.0, budget=300)",
                          "cma_mae (reg_coeff=1.0, budget=600)"]
    for r in runs:  # group_by=[budget] (the CPU study) already names it
        r.label = f"{r.algo} (budget={r.budget})"
    assert [g.label for g in group_runs(runs)][:2] == ["cma_mae (budget=300)",
                                                       "cma_mae (budget=600)"]


def test_pooling_on_request_says_so():
    runs = _quickstart_and_sweep()
    groups = group_runs(runs, split_budgets=False)
    assert [(g.label, g.budget, len(g.runs)) for g in groups] == [("cma_mae", None, 3),
                                                                   ("random", 300, 2)]
    assert budget_text(groups[0]) == "300, 600 (pooled)"
    assert qd_table(groups)["qd_mean"].iloc[0] == pytest.approx((900 + 400 + 420) / 3)
    (warning,) = mixed_budget_warnings(runs, pooled=True)
    assert "POOLED into one mean" in warning and "cma_mae6 (seed 1)" in warning
    # A pooled group is not tested against a single-budget one.
    assert significance_table(groups).empty
    assert incomparable_pairs(groups) == [("teleop", "cma_mae", "random")]


def test_welch_tests_compare_equal_budgets_only():
    groups = group_runs(_quickstart_and_sweep())
    sig = significance_table(groups)
    assert [(r.a, r.b) for r in sig.itertuples()] == [("cma_mae (budget=300)",
                                                        "random (budget=300)")]
    skipped = incomparable_pairs(groups)
    assert skipped == [("teleop", "cma_mae (budget=300)", "cma_mae (budget=600)"),
                       ("teleop", "cma_mae (budget=600)", "random (budget=300)")]
    md = significance_markdown(sig, experiment="x", alpha=0.05, skipped=skipped)
    assert "Not compared (different or pooled budgets)" in md
    assert "CMA-MAE (budget=600) vs Random Search (budget=300)" in md


# ------------------------------------------------------------------------------------- curves


@dataclasses.dataclass
class _Metric:
    step: int
    value: float
    timestamp: int = 0


class _FakeClient:
    def __init__(self, histories):
        self.histories = histories

    def get_metric_history(self, run_id, key):
        return [_Metric(s, v) for s, v in self.histories[run_id].get(key, {}).items()]


def _groups(*run_ids):
    return [Group(domain="teleop", label="cma_mae", algo="cma_mae",
                  runs=[dataclasses.replace(_run("cma_mae", i + 1, 0.0), run_id=rid)
                        for i, rid in enumerate(run_ids)])]


def test_curve_x_axis_from_the_evaluations_metric_or_from_the_step():
    qd = {1: 10.0, 2: 20.0, 3: 30.0}
    client = _FakeClient({
        # steps = outer iterations, evals/total maps them to evaluations
        "itr": {"archive/qd_score": qd, "evals/total": {1: 100.0, 2: 200.0, 3: 300.0}},
        # steps = evaluations, evals/total logged at the same steps
        "evals": {"archive/qd_score": {100: 10.0, 200: 20.0, 300: 30.0},
                  "evals/total": {100: 100.0, 200: 200.0, 300: 300.0}},
        # steps = evaluations, no evals/total at all
        "bare": {"archive/qd_score": {100: 10.0, 200: 20.0, 300: 30.0}},
    })
    (curve,) = collect_curves(client, _groups("itr", "evals", "bare"), grid_points=4)
    assert curve.grid.tolist() == [0.0, 100.0, 200.0, 300.0]
    assert np.array_equal(curve.runs[:, 1:], np.tile([10.0, 20.0, 30.0], (3, 1)))
    assert curve.n.tolist() == [0, 3, 3, 3]


def test_curve_ends_where_fewer_runs_remain(tmp_path, monkeypatch):
    client = _FakeClient({
        "long": {"archive/qd_score": {1: 10.0, 2: 20.0, 3: 30.0},
                 "evals/total": {1: 100.0, 2: 200.0, 3: 300.0}},
        "short": {"archive/qd_score": {1: 12.0}, "evals/total": {1: 100.0}},
        "empty": {},
    })
    (curve,) = collect_curves(client, _groups("long", "short", "empty"), grid_points=4)
    assert curve.n.tolist() == [0, 2, 1, 1] and curve.full_n == 2
    assert full_coverage(curve).tolist() == [False, True, False, False]
    figs = []
    orig = curves_mod.save_figure
    monkeypatch.setattr(curves_mod, "save_figure",
                        lambda fig, path, **kw: figs.append(fig) or orig(fig, path, **kw))
    path = plot_curves([curve], tmp_path / "c.png")
    with Image.open(path) as im:
        assert min(im.info["dpi"]) >= FIGURE_DPI - 0.5
    ax = figs[0].axes[0]
    line = ax.get_lines()[0]
    # Drawn only at 100 evaluations, where both runs with a history contribute; the third run
    # has no history at all, and the legend says so.
    assert line.get_xdata().tolist() == [100.0] and line.get_ydata().tolist() == [11.0]
    assert ax.get_legend().get_texts()[0].get_text() == "CMA-MAE (n=2 of 3 runs)"


# ------------------------------------------------------------------------ figures and labels


def objective_label_of(domain_cfg) -> str:
    return build_domain(domain_cfg).objective.axis_label


TELEOP_LABEL = "time to reach the goal (s; 10 = never reached)"
COLLAB_LABEL = "team completion time (s; 100 = timed out)"


def test_objective_labels_carry_meaning_and_unit():
    """What the objective is and its unit: the domain's own fact (:attr:`Domain.objective`)."""
    assert objective_label_of(compose_config(["domain=teleop"]).domain) == TELEOP_LABEL
    assert objective_label_of(compose_config(["domain=teleop_blend"]).domain) == \
        "time to reach the goal (s; 20 = never reached)"
    for name in ("collab1", "collab2", "collab1_human"):
        assert objective_label_of(compose_config([f"domain={name}"]).domain) == COLLAB_LABEL
    high = compose_config(["experiment=high_team", "algo=sas", "domain=collab1"]).domain
    assert objective_label_of(high) == "100 s − team completion time (s)"


def _panel(domain, label, dims, ranges, objective_range, objective_label_text, n=5):
    rng = np.random.default_rng(0)
    index = rng.choice(int(np.prod(dims)), size=n, replace=False)
    arch = pd.DataFrame({"index": index, "objective": rng.uniform(*objective_range, size=n)})
    return ArchivePanel(domain=domain, label=label, archive=arch, dims=dims, ranges=ranges,
                        objective_range=objective_range, measure_names=("m1", "m2"),
                        objective_label=objective_label_text)


def test_report_heatmaps_use_pyribs_and_label_their_colour_bars(tmp_path, monkeypatch):
    teleop, collab = TELEOP_LABEL, COLLAB_LABEL
    panels = [_panel("teleop", "random", (25, 100), ((0, 0.32), (0, 0.5)), (0, 10), teleop),
              _panel("collab1", "random", (27, 65), ((0.05, 0.32), (0.35, 1)), (0, 100), collab),
              _panel("collab1", "cma_mae", (27, 65), ((0.05, 0.32), (0.35, 1)), (0, 100), collab,
                     n=0)]
    calls, figs = [], []
    import ribs.visualize

    real = ribs.visualize.grid_archive_heatmap

    def spy(archive, ax=None, **kw):
        calls.append((tuple(archive.dims), len(kw["df"])))
        return real(archive, ax=ax, **kw)

    monkeypatch.setattr(ribs.visualize, "grid_archive_heatmap", spy)
    orig = heatmaps_mod.save_figure
    monkeypatch.setattr(heatmaps_mod, "save_figure",
                        lambda fig, path, **kw: figs.append(fig) or orig(fig, path, **kw))
    path = plot_heatmap_grid(panels, tmp_path / "h.png")
    assert calls == [((25, 100), 5), ((27, 65), 5), ((27, 65), 0)]
    bars = [ax.get_xlabel() for ax in figs[0].axes if ax.get_label() == "<colorbar>"]
    assert bars == [teleop, collab]
    # The pyribs cells are those of archive_grid: same objective in the same place.
    mesh = figs[0].axes[0].collections[-1]
    grid = heatmaps_mod.archive_grid(panels[0].archive, (25, 100))
    assert np.array_equal(np.ma.filled(mesh.get_array(), np.nan).reshape(100, 25),
                          grid.T, equal_nan=True)
    with Image.open(path) as im:
        assert min(im.info["dpi"]) >= FIGURE_DPI - 0.5


def test_group_curve_full_n_without_count():
    runs = np.array([[1.0, 2.0], [1.0, np.nan], [np.nan, np.nan]])
    c = GroupCurve(domain="d", label="a", grid=np.array([0.0, 1.0]), runs=runs,
                   mean=np.array([1.0, 2.0]), se=np.array([0.0, np.nan]), n=np.array([2, 1]))
    assert c.full_n == 2 and full_coverage(c).tolist() == [True, False]


# ------------------------------------------------------------------------- the whole report


BUDGET_EXPERIMENT = "report-budgets"


@pytest.fixture(scope="module")
def budget_store(store):
    """Random search on teleop: seeds 1, 2 at 40 evaluations and seed 3 at 20 (a quickstart
    run beside a sweep, in small)."""
    from report_support import ensure_experiment, tiny_run

    ensure_experiment(store.uri, BUDGET_EXPERIMENT, store.root / "artifacts-budgets")
    runs = {}
    for seed, budget in ((1, 40), (2, 40), (3, 20)):
        runs[seed] = tiny_run(store.uri, BUDGET_EXPERIMENT, store.root / f"budget_s{seed}",
                              ["algo=random", "algo.batch_size=20", "domain=teleop",
                               f"seed={seed}", f"budget={budget}"])
    return store, runs


def _report(store, out, *extra):
    from sasgen.report.build import build_report
    from sasgen.report.config import ReportConfig, parse_args

    return build_report(parse_args(ReportConfig, "report", [
        f"experiment={BUDGET_EXPERIMENT}", f"tracking_uri={store.uri}", f"out={out}",
        "grid_points=41", "log_to_mlflow=false", *extra]))


def test_report_keeps_budgets_apart_and_names_the_runs(budget_store, tmp_path, caplog):
    store, runs = budget_store
    with caplog.at_level("WARNING", logger="sasgen.report"):
        rep = _report(store, tmp_path)
    assert [(g.label, g.budget, g.seeds) for g in rep.groups] == [
        ("random (budget=20)", 20, [3]), ("random (budget=40)", 40, [1, 2])]
    (warning,) = rep.warnings
    assert f"budget 20: {runs[3][:8]} (seed 3); budget 40: {runs[1][:8]} (seed 1), " \
           f"{runs[2][:8]} (seed 2)" in warning
    assert warning in caplog.text
    assert f"> **Warning:** {warning}" in (rep.out / "README.md").read_text()
    assert f"> **Warning:** {warning}" in (rep.out / "qd_table.md").read_text()
    qd = pd.read_csv(rep.out / "qd_table.csv")
    assert qd["n"].tolist() == [1, 2] and qd["budget"].tolist() == [20, 40]
    assert qd["evals_mean"].tolist() == [20.0, 40.0]
    assert pd.read_csv(rep.out / "significance.csv").empty  # 20 vs 40 is not tested
    assert "Random Search (budget=20) vs Random Search (budget=40)" in \
        (rep.out / "significance.md").read_text()
    curves = pd.read_csv(rep.out / "qd_curves.csv")
    short = curves[curves["label"] == "random (budget=20)"]
    assert short[short["evals"] > 20]["n"].eq(0).all()
    assert short[short["evals"] == 20]["n"].tolist() == [1]
    for png in sorted(rep.out.glob("*.png")):
        with Image.open(png) as im:
            assert min(im.info["dpi"]) >= FIGURE_DPI - 0.5, png.name


def test_report_pools_budgets_only_when_asked_and_says_so(budget_store, tmp_path):
    store, runs = budget_store
    rep = _report(store, tmp_path, "pool_budgets=true")
    (group,) = rep.groups
    assert (group.label, group.budget, group.seeds) == ("random", None, [1, 2, 3])
    (warning,) = rep.warnings
    assert "POOLED into one mean" in warning and runs[3][:8] in warning
    qd = pd.read_csv(rep.out / "qd_table.csv")
    assert qd["budget"].tolist() == ["20, 40 (pooled)"] and qd["n"].tolist() == [3]
    curves = pd.read_csv(rep.out / "qd_curves.csv")
    # Three runs up to 20 evaluations, two after: n is given at every point.
    assert curves[curves["evals"] == 20]["n"].tolist() == [3]
    assert curves[curves["evals"] > 20]["n"].eq(2).all()


def test_report_heatmap_panels_carry_the_objective_label(budget_store):
    from sasgen.report.build import heatmap_panels
    from sasgen.report.domain_info import domain_info
    from sasgen.report.runs import client_for, fetch_runs

    store, _ = budget_store
    client = client_for(store.uri)
    groups = group_runs(fetch_runs(client, [BUDGET_EXPERIMENT]))
    info = domain_info(client, groups[0].runs[0])
    assert info.objective_label == TELEOP_LABEL
    panels = heatmap_panels(client, groups, {"teleop": info})
    assert [p.objective_label for p in panels] == [TELEOP_LABEL] * 2
