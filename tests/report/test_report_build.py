"""The experiment report on tiny runs: groups, numbers checked by hand, files, the report run."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from report_support import REPORT_EXPERIMENT, png_is_nontrivial
from scipy import stats

from sasgen.report.build import build_report
from sasgen.report.config import ReportConfig, parse_args
from sasgen.report.runs import REPORT_TAG, client_for, fetch_runs


@pytest.fixture(scope="module")
def report(store, tmp_path_factory):
    out = tmp_path_factory.mktemp("report-out")
    cfg = parse_args(ReportConfig, "report", [f"experiment={REPORT_EXPERIMENT}",
                                              f"tracking_uri={store.uri}", f"out={out}",
                                              "grid_points=50"])
    return build_report(cfg)


def _final(client, run_id: str, key: str) -> float:
    hist = sorted(client.get_metric_history(run_id, key), key=lambda m: (m.step, m.timestamp))
    return hist[-1].value


def test_groups_are_domain_by_algorithm(report, store):
    assert [(g.domain, g.label, g.seeds) for g in report.groups] == [
        ("teleop", "cma_mae", [1, 2]), ("teleop", "random", [1, 2])]
    assert {r.run_id for g in report.groups for r in g.runs} == set(store.runs.values())


def test_qd_table_mean_and_standard_error_by_hand(report, store):
    client = store.client()
    df = pd.read_csv(report.out / "qd_table.csv")
    assert list(df["algo"]) == ["cma_mae", "random"] and list(df["n"]) == [2, 2]
    for algo in ("cma_mae", "random"):
        row = df[df["algo"] == algo].iloc[0]
        qd = [_final(client, store.runs[(algo, "teleop", s)], "archive/qd_score") for s in (1, 2)]
        cov = [_final(client, store.runs[(algo, "teleop", s)], "archive/coverage") for s in (1, 2)]
        best = [_final(client, store.runs[(algo, "teleop", s)], "archive/obj_max") for s in (1, 2)]
        # Two values: mean (a + b) / 2, SE = std(ddof=1) / sqrt(2) = |a - b| / 2.
        assert row["qd_mean"] == pytest.approx((qd[0] + qd[1]) / 2, rel=1e-12)
        assert row["qd_se"] == pytest.approx(abs(qd[0] - qd[1]) / 2, rel=1e-12, abs=1e-12)
        assert row["coverage_mean"] == pytest.approx(np.mean(cov), rel=1e-12)
        assert row["obj_max_mean"] == pytest.approx(np.mean(best), rel=1e-12)
        # Normalized QD-score: QD / (cells (max_obj - min_obj)) = QD / (25 * 100 * 10).
        assert row["cells"] == 2500 and (row["obj_min"], row["obj_max"]) == (0.0, 10.0)
        assert row["norm_qd_mean"] == pytest.approx(np.mean(qd) / 25000.0, rel=1e-12)
        logged = [_final(client, store.runs[(algo, "teleop", s)], "archive/qd_score_per_cell_range")
                  for s in (1, 2)]
        assert row["norm_qd_mean"] == pytest.approx(np.mean(logged), rel=1e-9)
        assert row["evals_mean"] == 40
    md = (report.out / "qd_table.md").read_text()
    cma = df[df["algo"] == "cma_mae"].iloc[0]
    assert f"| CMA-MAE | {cma['qd_mean']:.2f} ± {cma['qd_se']:.2f} (n=2) |" in md
    assert "Random Search" in md and "Normalized QD-score" in md


def test_significance_is_welch(report, store):
    client = store.client()
    df = pd.read_csv(report.out / "significance.csv")
    assert len(df) == 1
    row = df.iloc[0]
    a = [_final(client, store.runs[("cma_mae", "teleop", s)], "archive/qd_score") for s in (1, 2)]
    b = [_final(client, store.runs[("random", "teleop", s)], "archive/qd_score") for s in (1, 2)]
    want = stats.ttest_ind(a, b, equal_var=False)
    assert (row["a"], row["b"]) == ("cma_mae", "random")
    if math.isfinite(want.statistic):
        assert row["t"] == pytest.approx(want.statistic) and row["p"] == pytest.approx(want.pvalue)
        assert row["p_holm"] == pytest.approx(want.pvalue)  # a single test: Holm = raw p
    assert "Welch" in (report.out / "significance.md").read_text()


def test_curves_and_heatmaps_are_real_pictures(report):
    for name in ("qd_curves.png", "heatmaps.png", "heatmaps_teleop.png"):
        path = report.out / name
        assert path.is_file() and path.stat().st_size > 10_000, name
        assert png_is_nontrivial(path), name
    curves = pd.read_csv(report.out / "qd_curves.csv")
    assert set(curves["label"]) == {"cma_mae", "random"} and len(curves) == 2 * 50
    end = curves[curves["evals"] == curves["evals"].max()]
    table = pd.read_csv(report.out / "qd_table.csv")
    for _, r in end.iterrows():  # the curve ends at the table's final mean
        want = table[table["label"] == r["label"]].iloc[0]["qd_mean"]
        assert r["mean"] == pytest.approx(want) and r["n"] == 2
    assert (curves["evals"].min(), curves["evals"].max()) == (0.0, 40.0)


def test_report_run_is_logged_and_not_read_back(report, store):
    client = client_for(store.uri)
    run = client.get_run(report.run_id)
    assert run.info.status == "FINISHED" and run.data.tags[REPORT_TAG] == "true"
    names = {f.path for f in client.list_artifacts(report.run_id, "report")}
    for name in ("qd_table.md", "qd_table.csv", "significance.csv", "qd_curves.png",
                 "heatmaps.png", "surrogate_logged.md", "README.md"):
        assert f"report/{name}" in names
    again = fetch_runs(client, [REPORT_EXPERIMENT])
    assert {r.run_id for r in again} == set(store.runs.values())


def test_no_surrogate_runs_means_empty_logged_table(report):
    assert report.surrogate.empty
    assert "no run with a surrogate" in (report.out / "surrogate_logged.md").read_text()


def test_cli_filters_and_usage_errors(store, tmp_path, capsys):
    from sasgen.report.__main__ import main

    # tracking.uri=, the key of a run, is the report's tracking_uri= too
    rc = main([f"experiment={REPORT_EXPERIMENT}", f"tracking.uri={store.uri}",
               f"out={tmp_path}", "algos=[random]", "log_to_mlflow=false", "grid_points=10"])
    assert rc == 0
    df = pd.read_csv(tmp_path / "qd_table.csv")
    assert list(df["algo"]) == ["random"]
    assert pd.read_csv(tmp_path / "significance.csv").empty
    assert main([f"tracking_uri={store.uri}"]) == 2  # experiment= missing
    missing = tmp_path / "elsewhere" / "mlflow.db"
    assert main([f"experiment={REPORT_EXPERIMENT}", f"tracking.uri=sqlite:///{missing}"]) == 2
    assert "no MLflow store at" in capsys.readouterr().err and not missing.exists()
    assert main(["experiment=nope", f"tracking_uri={store.uri}"]) == 2
    err = capsys.readouterr().err
    assert "experiment" in err and "nope" in err


def test_the_report_needs_only_the_store_when_the_domain_code_is_missing(
        report, store, tmp_path, monkeypatch, caplog):
    """A laptop reading a cluster's store: the domain's module is not importable. The report
    says so in one line and writes the same tables and curves from the runs' params and
    metrics, with the measure labels the runs logged (facts.*)."""
    import sasgen.domains
    from sasgen.config import ConfigError

    def missing(cfg):
        raise ConfigError("invalid config: domain._target_: cannot import "
                          "'highway_domain.HighwayDomain' (No module named 'highway_domain')")

    monkeypatch.setattr(sasgen.domains, "build_domain", missing)
    cfg = parse_args(ReportConfig, "report", [f"experiment={REPORT_EXPERIMENT}",
                                              f"tracking.uri={store.uri}", f"out={tmp_path}",
                                              "grid_points=50", "log_to_mlflow=false"])
    with caplog.at_level("WARNING", logger="sasgen"):
        outcome = build_report(cfg)
    lines = [r.getMessage() for r in caplog.records if "not available here" in r.getMessage()]
    assert len(lines) == 1 and "highway_domain" in lines[0]
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "qd_table.csv"),
                                  pd.read_csv(report.out / "qd_table.csv"))
    assert png_is_nontrivial(tmp_path / "qd_curves.png")
    teleop = next(g for g in outcome.groups if g.domain == "teleop")
    assert teleop.runs
    from sasgen.report.domain_info import domain_info

    info = domain_info(store.client(), teleop.runs[0])
    assert info.domain is None and info.measure_labels[0].startswith(info.measure_names[0])
    assert info.measure_names[0] != "measure 1" and "(s" in info.objective_label
