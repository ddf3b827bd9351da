"""Model-free baselines end to end on the real teleoperation domain (tiny budgets)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from support import compose_config

from sasgen.run import run
from sasgen.tracking import MemorySink


def _run(tmp_path, overrides, name="run"):
    cfg = compose_config(["tracking.enabled=false", "progress=false"] + overrides)
    mem = MemorySink()
    result = run(cfg, output_dir=tmp_path / name, extra_sinks=[mem])
    return result, mem


@pytest.mark.parametrize("algo, budget, per_itr", [("random", 130, 100), ("map_elites", 50, 20),
                                                   ("cma_mae", 60, 296)])
def test_runs_exactly_the_budget(tmp_path, algo, budget, per_itr):
    result, mem = _run(tmp_path, [f"algo={algo}", "domain=teleop", f"budget={budget}", "seed=3"])
    algo_obj = result.algorithm
    assert algo_obj.evals == budget  # last batch truncated
    assert algo_obj.itr == -(-budget // per_itr)
    batches = [m["evals/batch"] for _, m in mem.metrics if "evals/batch" in m]
    assert sum(batches) == budget and max(batches) <= per_itr
    # The metric step is the number of real evaluations; the outer iteration is a metric.
    totals = mem.series("evals/total")
    assert totals[0] == (0, 0.0) and totals[-1] == (budget, float(budget))
    assert all(step == value for step, value in totals)
    assert [v for _, v in mem.series("outer_itr")] == list(range(algo_obj.itr + 1))
    # Final archive: raw objective (time in [0, 10] s), 2-D measures inside their ranges.
    df = pd.read_parquet(result.output_dir / "archive" / "final_archive.parquet")
    assert len(df) == algo_obj.final_archive.stats.num_elites > 0
    assert df["objective"].between(0.0, 10.0).all()
    qd = mem.series("archive/qd_score")[-1][1]
    assert qd == pytest.approx(df["objective"].sum())
    assert (result.output_dir / "heatmaps" / "final_archive.png").stat().st_size > 1000
    assert (result.output_dir / "DONE").exists()


def test_random_search_samples_the_nominal_box(tmp_path):
    result, _ = _run(tmp_path, ["algo=random", "domain=teleop", "budget=100"])
    sols = result.algorithm.final_archive.data("solution")
    assert np.all(sols[:, [0, 2]] >= 0.52) and np.all(sols[:, [0, 2]] <= 0.68)
    assert np.all(sols[:, [1, 3]] >= -0.08) and np.all(sols[:, [1, 3]] <= 0.18)
    assert np.all(np.abs(sols[:, 4:]) <= 0.05)


def test_same_seed_same_archive_different_seed_differs(tmp_path):
    a, _ = _run(tmp_path, ["algo=cma_mae", "budget=80", "seed=5"], "a")
    b, _ = _run(tmp_path, ["algo=cma_mae", "budget=80", "seed=5"], "b")
    c, _ = _run(tmp_path, ["algo=cma_mae", "budget=80", "seed=6"], "c")
    da = a.algorithm.final_archive.data(return_type="pandas")
    db = b.algorithm.final_archive.data(return_type="pandas")
    pd.testing.assert_frame_equal(da.sort_values("index").reset_index(drop=True),
                                  db.sort_values("index").reset_index(drop=True))
    dc = c.algorithm.final_archive.data("solution")
    assert not np.array_equal(np.sort(da.get_field("solution"), axis=0), np.sort(dc, axis=0))


def test_failed_evaluations_are_counted_and_kept_out(tmp_path, monkeypatch):
    """A crashing simulation is a counted, logged failure; the run goes on."""
    from sasgen.domains.teleop import TeleopDomain

    original = TeleopDomain.simulate

    def flaky(self, solution, *, seed, record=False):
        if solution[0] > 0.6:  # about half of the uniform samples
            raise RuntimeError("simulated crash")
        return original(self, solution, seed=seed, record=record)

    monkeypatch.setattr(TeleopDomain, "simulate", flaky)
    result, mem = _run(tmp_path, ["algo=random", "budget=100", "eval.isolation=none"])
    algo = result.algorithm
    assert 20 < algo.failed < 80 and algo.evals == 100
    assert mem.series("evals/failed")[-1][1] == algo.failed
    assert np.all(algo.final_archive.data("solution")[:, 0] <= 0.6)
    assert all("simulated crash" in f.reason for f in algo.failures)
    table = pd.read_csv(result.output_dir / "failures.csv")
    assert len(table) == algo.failed


def test_metrics_and_artifacts_land_in_mlflow(tmp_path, mlflow_uri):
    from mlflow.tracking import MlflowClient

    cfg = compose_config(["algo=map_elites", "budget=40", "progress=false",
                          f"tracking.uri={mlflow_uri}", "tracking.experiment=e2e-test"])
    result = run(cfg, output_dir=tmp_path / "run")
    client = MlflowClient(tracking_uri=mlflow_uri)
    r = client.get_run(result.run_id)
    assert r.info.status == "FINISHED"
    assert r.data.tags["algo"] == "map_elites" and r.data.tags["domain"] == "teleop"
    assert r.data.params["budget"] == "40" and r.data.params["domain.map_elites.batch_size"] == "20"
    hist = client.get_metric_history(result.run_id, "archive/qd_score")
    assert [m.step for m in hist] == [0, 20, 40]
    for key in ("archive/coverage", "archive/num_elites", "archive/obj_max", "evals/total",
                "evals/failed", "time/itr_s"):
        assert key in r.data.metrics, key
    arts = {f.path for f in client.list_artifacts(result.run_id)}
    assert {"archive", "heatmaps", "config", "failures", "metrics"} <= arts
    assert {f.path for f in client.list_artifacts(result.run_id, "archive")} >= {
        "archive/final_archive.parquet"}


@pytest.mark.parametrize("algo", ["cma_mae", "map_elites", "random"])
def test_an_iteration_where_every_evaluation_fails_is_survived(tmp_path, monkeypatch, algo):
    """Every evaluation of the first two batches fails, so nothing enters the search archive
    and CMA-MAE's emitters restart on an empty archive (pyribs raises IndexError there): the
    failures are counted and written, a checkpoint exists, and the run goes on to its budget."""
    from sasgen.checkpoint import CHECKPOINT_NAME
    from sasgen.domains.teleop import TeleopDomain

    original = TeleopDomain.simulate
    batch = {"cma_mae": 8 * 5, "map_elites": 20, "random": 20}[algo]
    calls = {"n": 0}

    def failing_first(self, solution, *, seed, record=False):
        calls["n"] += 1
        if calls["n"] <= 2 * batch:
            raise RuntimeError("injected failure")
        return original(self, solution, seed=seed, record=record)

    monkeypatch.setattr(TeleopDomain, "simulate", failing_first)
    overrides = [f"algo={algo}", "domain=teleop", f"budget={3 * batch}", "seed=1",
                 "eval.isolation=none"]  # the fault is patched into this process
    if algo != "map_elites":
        overrides.append(f"algo.batch_size={batch // (8 if algo == 'cma_mae' else 1)}")
    # pyribs warns that the archive stayed empty through the failed batches: it must have.
    with pytest.warns(UserWarning, match="still empty after adding solutions"):
        result, mem = _run(tmp_path, overrides)
    a = result.algorithm
    assert a.evals == 3 * batch and a.failed == 2 * batch
    assert (result.output_dir / CHECKPOINT_NAME).exists()
    assert len(pd.read_csv(result.output_dir / "failures.csv")) == 2 * batch
    assert a.final_archive.stats.num_elites > 0  # the third batch was inserted
    if algo == "cma_mae":
        # The empty-archive policy: the emitters restarted from x0 (pyribs counts restarts).
        assert sum(e.restarts for e in a.scheduler.emitters) > 0
