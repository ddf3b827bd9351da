"""Unit tests of the report building blocks: statistics, curves, parser, run filtering, tables."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from report_support import ensure_experiment
from scipy import stats

from sasgen.inspect.config import ReplayConfig
from sasgen.report.config import ReportConfig, UsageError, parse_args
from sasgen.report.heatmaps import archive_grid
from sasgen.report.runs import REPORT_TAG, Group, RunRecord, client_for, fetch_runs, group_runs
from sasgen.report.stats import holm, interpolate_curve, mean_se, mean_se_curves, welch
from sasgen.report.tables import markdown_table, qd_table, significance_table


def test_mean_se_by_hand():
    m, se, n = mean_se([1.0, 2.0, 4.0, math.nan])
    assert (m, n) == (pytest.approx(7 / 3), 3)
    assert se == pytest.approx(np.std([1, 2, 4], ddof=1) / math.sqrt(3))
    assert math.isnan(mean_se([5.0])[1]) and mean_se([])[2] == 0


def test_welch_matches_scipy_and_needs_two_values():
    a, b = [1.0, 2.0, 3.5], [4.0, 4.5, 7.0, 8.0]
    t, p = welch(a, b)
    want = stats.ttest_ind(a, b, equal_var=False)
    assert (t, p) == (pytest.approx(want.statistic), pytest.approx(want.pvalue))
    assert all(math.isnan(v) for v in welch([1.0], b))


def test_holm():
    assert holm([0.01, 0.04, 0.03, math.nan]) == pytest.approx([0.03, 0.06, 0.06, math.nan],
                                                                nan_ok=True)


def test_interpolation_masks_outside_and_keeps_last_duplicate():
    grid = np.array([0.0, 5.0, 10.0, 15.0, 20.0])
    y = interpolate_curve([0, 10, 10, 20], [0.0, 1.0, 3.0, 5.0], grid)
    assert y.tolist() == [0.0, 1.5, 3.0, 4.0, 5.0]
    short = interpolate_curve([0, 10], [0.0, 2.0], grid)
    assert short[:3].tolist() == [0.0, 1.0, 2.0] and np.isnan(short[3:]).all()
    mean, se, n = mean_se_curves(np.stack([y, short]))
    assert n.tolist() == [2, 2, 2, 1, 1]
    assert mean.tolist() == [0.0, 1.25, 2.5, 4.0, 5.0]
    assert se[1] == pytest.approx(abs(1.5 - 1.0) / 2) and np.isnan(se[3])


def test_parser_keeps_run_ids_verbatim_and_rejects_bad_keys():
    cfg = parse_args(ReplayConfig, "replay", ["run_id=1e5", "cell=3,40", "gif.frames=5"])
    assert cfg.run_id == "1e5" and cfg.cell == "3,40" and cfg.gif.frames == 5 and not cfg.best
    assert parse_args(ReplayConfig, "replay", ["run_id=x", "best"], flags=("best",)).best
    cfg = parse_args(ReportConfig, "report", ["experiment=a,b", "group_by=[domain.reg_coeff]"])
    assert cfg.experiment == "a,b" and list(cfg.group_by) == ["domain.reg_coeff"]
    cfg = parse_args(ReportConfig, "report", ["experiment=a", "algos=sas,dsas", "domains=teleop"])
    assert list(cfg.algos) == ["sas", "dsas"] and list(cfg.domains) == ["teleop"]
    with pytest.raises(UsageError, match="nope"):
        parse_args(ReportConfig, "report", ["experiment=a", "nope=1"])
    with pytest.raises(UsageError, match="grid_points"):
        parse_args(ReportConfig, "report", ["experiment=a", "grid_points=many"])
    with pytest.raises(UsageError, match="experiment"):
        parse_args(ReportConfig, "report", [])
    with pytest.raises(UsageError, match="key=value"):
        parse_args(ReportConfig, "report", ["experiment=a", "best"])


def _record(algo, domain, seed, qd, **params):
    base = {"domain.final_archive.dims": "[25, 100]", "domain.objective_range": "[0.0, 10.0]"}
    base.update({k.replace("__", "."): str(v) for k, v in params.items()})
    return RunRecord(run_id=f"{algo}-{domain}-{seed}", experiment_id="0", name="", algo=algo,
                     domain=domain, seed=seed, params=base,
                     metrics={"archive/qd_score": qd, "archive/coverage": 0.1,
                              "archive/obj_max": 10.0, "archive/num_elites": 5.0,
                              "evals/total": 100.0}, tags={}, label=algo)


def test_grouping_order_and_tables():
    runs = [_record("random", "collab1", 2, 3.0), _record("random", "collab1", 1, 1.0),
            _record("dsas", "collab1", 1, 10.0), _record("dsas", "collab1", 2, 12.0),
            _record("cma_mae", "teleop", 1, 5.0)]
    groups = group_runs(runs, domain_order=["teleop", "collab1"])
    assert [(g.domain, g.label, g.seeds) for g in groups] == [
        ("teleop", "cma_mae", [1]), ("collab1", "dsas", [1, 2]), ("collab1", "random", [1, 2])]
    # without a preferred order the domains are alphabetical
    assert [g.domain for g in group_runs(runs)] == ["collab1", "collab1", "teleop"]
    qd = qd_table(groups)
    assert qd["qd_mean"].tolist() == [5.0, 11.0, 2.0] and math.isnan(qd["qd_se"].iloc[0])
    assert qd["qd_se"].iloc[1] == pytest.approx(1.0)
    sig = significance_table(groups)
    assert len(sig) == 1 and (sig.iloc[0]["a"], sig.iloc[0]["b"]) == ("dsas", "random")
    assert sig.iloc[0]["t"] > 0


def test_markdown_table_escapes_pipes():
    assert markdown_table(["a", "b"], [["x|y", 1]]) == "| a | b |\n|---|---|\n| x\\|y | 1 |\n"


def test_archive_grid_uses_pyribs_cell_order():
    from ribs.archives import GridArchive

    arch = GridArchive(solution_dim=1, dims=[4, 3], ranges=[(0, 1), (0, 1)])
    arch.add(np.zeros((2, 1)), np.array([1.0, 2.0]), np.array([[0.9, 0.1], [0.1, 0.7]]))
    grid = archive_grid(arch.data(return_type="pandas"), (4, 3))
    assert grid[3, 0] == 1.0 and grid[0, 2] == 2.0 and np.isnan(grid).sum() == 10


def test_fetch_skips_parents_reports_unfinished_and_untagged(tmp_path, mlflow_uri):
    from mlflow.tracking import MlflowClient

    uri = mlflow_uri
    ensure_experiment(uri, "filters", tmp_path / "art")
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name("filters").experiment_id
    parent = client.create_run(exp, tags={"sweep": "true"}).info.run_id
    child = client.create_run(exp, tags={"algo": "random", "domain": "teleop", "seed": "1",
                                         "mlflow.parentRunId": parent}).info.run_id
    running = client.create_run(exp, tags={"algo": "random", "domain": "teleop", "seed": "2"})
    report = client.create_run(exp, tags={REPORT_TAG: "true", "algo": "x", "domain": "y"})
    untagged = client.create_run(exp)
    for rid in (parent, child, report.info.run_id, untagged.info.run_id):
        client.set_terminated(rid, "FINISHED")
    del running
    got = fetch_runs(client_for(uri), ["filters"])
    assert [r.run_id for r in got] == [child] and got[0].seed == 1
    with pytest.raises(LookupError, match="nope"):
        fetch_runs(client, ["nope"])


def test_group_values_in_seed_order():
    g = Group(domain="d", label="a", algo="a",
              runs=[_record("a", "d", 1, 1.0), _record("a", "d", 2, 2.0)])
    assert g.values("archive/qd_score").tolist() == [1.0, 2.0]
    assert isinstance(qd_table([g]), pd.DataFrame)


def test_the_reading_commands_keep_mlflow_info_lines_off_the_terminal(tmp_path):
    """client_for (report, explorer, replay) puts MLflow's and alembic's loggers at WARNING,
    so "Create SQLAlchemy engine ..." is not printed; a store that does not exist is named,
    not created."""
    import logging

    from sasgen.report.runs import client_for

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    logging.getLogger("mlflow").setLevel(logging.INFO)
    with pytest.raises(LookupError, match="no MLflow store at"):
        client_for(uri, must_exist=True)
    assert not (tmp_path / "mlflow.db").exists()
    from mlflow.tracking import MlflowClient

    MlflowClient(tracking_uri=uri).search_experiments()  # the store now exists
    client_for(uri).search_experiments()
    assert logging.getLogger("mlflow").level == logging.WARNING
    assert logging.getLogger("alembic").level == logging.WARNING


def test_a_long_domain_label_is_wrapped_not_cut(tmp_path):
    """The curves' panel title wraps a long label into lines that fit the panel."""
    from sasgen.report.curves import draw_curves
    from sasgen.viz.figures import new_figure, wrap_title

    label = "Highway merging with IDM/MOBIL drivers and an aggressive ego vehicle (ramp)"
    fig = new_figure(figsize=(4.6, 3.6))
    ax = fig.add_subplot()
    draw_curves(ax, [], {}, title=label)
    lines = ax.get_title().split("\n")
    assert len(lines) > 1 and all(len(line) <= 42 for line in lines)
    assert " ".join(lines) == label
    assert wrap_title("", 10) == "" and wrap_title("short", 10) == "short"
