"""The archive metrics at N evaluations inside longer runs (``at_evals=``)."""

from __future__ import annotations

import pandas as pd
import pytest
from report_support import REPORT_EXPERIMENT

from sasgen.report.at_evals import groups_at, metrics_at
from sasgen.report.build import build_report
from sasgen.report.config import ReportConfig, parse_args
from sasgen.report.runs import Group, RunRecord
from sasgen.report.tables import comparable, significance_table

HIST = {"evals/total": {0: 0.0, 1: 296.0, 2: 592.0, 3: 888.0},
        "archive/qd_score": {0: 0.0, 1: 10.0, 2: 25.0, 3: 31.0},
        "archive/coverage": {1: 0.1, 2: 0.2, 3: 0.3}}


def test_metrics_at_the_last_logged_point_not_above():
    assert metrics_at(HIST, 600) == {"evals/total": 592.0, "archive/qd_score": 25.0,
                                     "archive/coverage": 0.2}
    assert metrics_at(HIST, 592)["archive/qd_score"] == 25.0  # exactly N counts
    assert metrics_at(HIST, 100) == {"evals/total": 0.0, "archive/qd_score": 0.0}
    assert metrics_at({"evals/total": {1: 50.0}}, 10) is None


def _run(algo, seed, budget, qd):
    return RunRecord(run_id=f"{algo}-{seed}", experiment_id="0", name="", algo=algo,
                     domain="toy", seed=seed, params={"budget": str(budget)},
                     metrics={"archive/qd_score": qd}, tags={}, label=algo)


def test_groups_at_n_drop_short_runs_and_compare_longer_budgets():
    long = Group(domain="toy", label="cma_mae", algo="cma_mae", budget=3000,
                 runs=[_run("cma_mae", s, 3000, 99.0) for s in (1, 2)])
    short = Group(domain="toy", label="dsas", algo="dsas", budget=500,
                  runs=[_run("dsas", s, 500, 50.0) for s in (1, 2)])
    def scaled(k):
        return {**HIST, "archive/qd_score": {s: k * v for s, v in HIST["archive/qd_score"].items()}}

    hist = {f"cma_mae-{s}": scaled(s) for s in (1, 2)} | {f"dsas-{s}": scaled(s + 2) for s in (1, 2)}
    assert not comparable(long, short)
    at = groups_at([long, short], 600, hist)
    assert [g.label for g in at] == ["cma_mae"]  # dsas ran only 500 evaluations
    assert at[0].values("archive/qd_score").tolist() == [25.0, 50.0]
    assert long.values("archive/qd_score").tolist() == [99.0, 99.0]  # the originals unchanged
    at = groups_at([long, short], 500, hist)
    assert [g.budget for g in at] == [500, 500] and comparable(*at)
    assert len(significance_table(at)) == 1


@pytest.fixture(scope="module")
def at_report(store, tmp_path_factory):
    out = tmp_path_factory.mktemp("at-evals")
    cfg = parse_args(ReportConfig, "report", [f"experiment={REPORT_EXPERIMENT}",
                                              f"tracking_uri={store.uri}", f"out={out}",
                                              "grid_points=20", "at_evals=[20,40]",
                                              "log_to_mlflow=false"])
    return build_report(cfg)


def test_at_the_budget_the_values_are_the_final_ones(at_report):
    at = pd.read_csv(at_report.out / "at_evals.csv")
    final = pd.read_csv(at_report.out / "qd_table.csv")
    at40 = at[at["at_evals"] == 40].reset_index(drop=True)
    pd.testing.assert_series_equal(at40["qd_mean"], final["qd_mean"])
    pd.testing.assert_series_equal(at40["coverage_mean"], final["coverage_mean"])


def test_at_20_the_values_are_the_logged_ones(at_report, store):
    client = store.client()
    at20 = pd.read_csv(at_report.out / "at_evals.csv").query("at_evals == 20")
    for _, row in at20.iterrows():
        values = []
        for run_id in row["run_ids"].split():
            ev = {m.step: m.value for m in client.get_metric_history(run_id, "evals/total")}
            qd = {m.step: m.value for m in client.get_metric_history(run_id, "archive/qd_score")}
            step = max(s for s, e in ev.items() if e <= 20)
            values.append(qd[step])
        assert row["qd_mean"] == pytest.approx(sum(values) / len(values))
        assert row["evals_mean"] <= 20
    md = (at_report.out / "at_evals.md").read_text()
    assert "## At 20 evaluations" in md and "## At 40 evaluations" in md
    assert "Pairwise tests of the QD-score at 40 evaluations" in md


def test_untestable_pairs_read_as_dashes_not_nan():
    # one run per group (a study's first seed): no t, no p, no verdict, "–" in every column
    from sasgen.report.at_evals import at_evals_markdown
    from sasgen.report.tables import qd_table

    def run(algo, seed, qd):
        r = _run(algo, seed, 600, qd)
        r.params.update({"domain.final_archive.dims": "[10, 10]",
                         "facts.objective_range": "[0.0, 10.0]"})
        return r

    one = [Group(domain="toy", label=a, algo=a, budget=600, runs=[run(a, 1, q)])
           for a, q in (("dsas", 30.0), ("random", 20.0))]
    two = [Group(domain="toy", label=a, algo=a, budget=600,
                 runs=[run(a, s, q + s) for s in (1, 2)])
           for a, q in (("dsas", 30.0), ("random", 20.0))]
    md1 = at_evals_markdown([(600, qd_table(one), significance_table(one))],
                            experiment="x", alpha=0.05)
    row = next(line for line in md1.splitlines() if line.startswith("| toy | dsas | random"))
    assert row.split(" | ")[3:] == ["+10.00", "–", "–", "–", "– |"]
    assert "nan" not in md1
    md2 = at_evals_markdown([(600, qd_table(two), significance_table(two))],
                            experiment="x", alpha=0.05)
    row = next(line for line in md2.splitlines() if line.startswith("| toy | dsas | random"))
    assert row.split(" | ")[4] != "–" and row.endswith(("| yes |", "| no |"))
