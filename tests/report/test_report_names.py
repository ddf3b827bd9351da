"""Each report's names, units and time-to-target rows come from its own runs, once.

Hand-made runs in the session's MLflow store (params and metrics only: no config artifact, so
the report reads the domain's facts from the params, as on a laptop without the domain's code):

* the algorithms' labels and the domains' titles are the report's own (:class:`~sasgen.report.
  runs.Names` of its runs), so a label one report read does not show in the next one;
* the surrogate table's objective column carries the objective's unit the runs logged
  (``facts.objective_unit``);
* the time-to-target tables are the functions' outputs, each run's crossings computed once.
"""

from __future__ import annotations

import time
import uuid

import pytest
from report_support import ensure_experiment

from sasgen.report.build import build_report
from sasgen.report.config import ReportConfig, parse_args

#: Final-archive QD-score at steps 0, 10, 20 per (algorithm, seed).
QD = {1: (0.0, 4.0, 9.0), 2: (0.0, 6.0, 8.0)}


def _run(client, exp_id: str, *, algo: str, seed: int, params: dict[str, str],
         surrogate: bool = False) -> str:
    from mlflow.entities import Metric, Param

    rid = client.create_run(exp_id, tags={"algo": algo, "domain": "toy",
                                          "seed": str(seed)}).info.run_id
    base = {"budget": "20", "domain.final_archive.dims": "[2, 2]",
            "domain.final_archive.ranges": "[[0.0, 1.0], [0.0, 1.0]]",
            "facts.objective_range": "[0.0, 10.0]", "domain.objective_norm": "10.0",
            "facts.measures": "['a', 'b']"}
    ts = int(time.time() * 1000)
    metrics = []
    for step, qd in zip((0, 10, 20), QD[seed]):
        metrics += [Metric("archive/qd_score", qd, ts, step),
                    Metric("evals/total", float(step), ts, step)]
        if step:
            metrics += [Metric("time/total_s", step / 10, ts, step),
                        Metric("time/eval_s", 0.5, ts, step)]
    metrics += [Metric(k, v, ts, 20) for k, v in (("archive/coverage", 0.5),
                                                  ("archive/obj_max", 5.0),
                                                  ("archive/num_elites", 2.0))]
    if surrogate:
        metrics += [Metric(k, v * seed, ts, 20) for k, v in (
            ("surrogate/mae_objective", 0.25), ("surrogate/mae_a", 0.1),
            ("surrogate/mae_b", 0.2), ("surrogate/cell_hit", 0.5),
            ("surrogate/cell_manhattan", 1.0))]
    client.log_batch(rid, metrics=metrics,
                     params=[Param(k, v) for k, v in {**base, **params}.items()])
    client.set_terminated(rid, "FINISHED")
    return rid


@pytest.fixture
def experiment(mlflow_uri, tmp_path):
    """``make(runs) -> name``: a new experiment of ``(algo, params, surrogate)`` runs, two
    seeds each."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=mlflow_uri)

    def make(runs) -> str:
        name = f"names-{uuid.uuid4().hex[:8]}"
        ensure_experiment(mlflow_uri, name, tmp_path / name)
        exp_id = client.get_experiment_by_name(name).experiment_id
        for algo, params, surrogate in runs:
            for seed in (1, 2):
                _run(client, exp_id, algo=algo, seed=seed, params=params, surrogate=surrogate)
        return name

    return make


def _report(uri: str, name: str, out, *extra: str):
    cfg = parse_args(ReportConfig, "report", [f"experiment={name}", f"tracking_uri={uri}",
                                              f"out={out}", "log_to_mlflow=false",
                                              "grid_points=5", *extra])
    return build_report(cfg)


def test_a_label_one_report_read_does_not_show_in_the_next(experiment, mlflow_uri, tmp_path):
    """The first report's outside algorithm (``walk``, labelled by its class) and its domain's
    title do not carry over to a second report whose runs logged neither (runs of before
    ``facts.algo_label``, or another study's ``walk``)."""
    first = experiment([("random", {"domain.label": "Toy world"}, False),
                        ("walk", {"facts.algo_label": "Random walk", "facts.algo_rank": "5",
                                  "domain.label": "Toy world"}, False)])
    second = experiment([("random", {}, False), ("walk", {}, False)])
    one = (_report(mlflow_uri, first, tmp_path / "one").out / "qd_table.md").read_text()
    assert "| Random walk |" in one and "| Random Search |" in one and "Toy world" in one
    two = (_report(mlflow_uri, second, tmp_path / "two").out / "qd_table.md").read_text()
    assert "| walk |" in two and "| Random Search |" in two
    assert "Random walk" not in two and "Toy world" not in two
    readme = (tmp_path / "two" / "README.md").read_text()
    assert "Random walk" not in readme and "| toy | walk |" in readme


def test_the_surrogate_table_takes_the_objectives_logged_unit(experiment, mlflow_uri, tmp_path):
    metres = experiment([("sas", {"facts.objective_unit": "m"}, True)])
    md = (_report(mlflow_uri, metres, tmp_path / "m").out / "surrogate_logged.md").read_text()
    assert "| objective MAE (m) |" in md and "(s)" not in md
    assert "| toy | SAS | 2 | 0.375 ± 0.125 | a: 0.1500 ± 0.0500 | b: 0.3000 ± 0.1000 |" in md
    seconds = experiment([("sas", {"facts.objective_unit": "s"}, True)])
    md = (_report(mlflow_uri, seconds, tmp_path / "s").out / "surrogate_logged.md").read_text()
    assert "| Domain | Algorithm | n | objective MAE (s) | measure 1 MAE |" in md
    unitless = experiment([("sas", {}, True)])  # logged no unit: none shown
    md = (_report(mlflow_uri, unitless, tmp_path / "u").out / "surrogate_logged.md").read_text()
    assert "| objective MAE |" in md


def test_the_time_to_target_rows_are_the_functions_computed_once(experiment, mlflow_uri,
                                                                 tmp_path, monkeypatch):
    """``time_to_target_runs.csv`` is :func:`crossings_frame` and ``time_to_target.csv`` is
    :func:`time_to_target_table` of the same targets, and the report finds each run's
    crossings once (the group table is built from the rows it writes)."""
    from mlflow.tracking import MlflowClient

    import sasgen.report.build
    import sasgen.report.time_to_target as ttt

    name = experiment([("random", {}, False), ("cma_mae", {}, False)])
    calls = []
    real = ttt.crossings_frame

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(ttt, "crossings_frame", counted)
    monkeypatch.setattr(sasgen.report.build, "crossings_frame", counted)
    outcome = _report(mlflow_uri, name, tmp_path / "t", "target=[cma_mae,5]")
    assert len(calls) == 1
    monkeypatch.undo()

    client = MlflowClient(tracking_uri=mlflow_uri)
    histories = ttt.collect_histories(client, outcome.groups)
    targets = ttt.resolve_targets([ttt.parse_target("cma_mae"), ttt.parse_target("5")],
                                  groups=outcome.groups, histories=histories)
    runs = ttt.crossings_frame(targets, groups=outcome.groups, histories=histories)
    table = ttt.time_to_target_table(targets, groups=outcome.groups, histories=histories)
    assert (outcome.out / "time_to_target_runs.csv").read_text() == runs.to_csv(index=False)
    assert (outcome.out / "time_to_target.csv").read_text() == table.to_csv(index=False)
    assert outcome.time_to_target.to_csv(index=False) == table.to_csv(index=False)
    # cma_mae's mean final QD-score 8.5: seed 2 (8) never reaches it; both reach 5
    assert list(table["n_reached"]) == [1, 1, 2, 2]
