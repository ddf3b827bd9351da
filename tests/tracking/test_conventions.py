"""MLflow conventions: the tracking URI default, context tags, the params that apply, the
end-of-run message, and progress that advances with the evaluations."""

from __future__ import annotations

import io
import logging
import subprocess
from pathlib import Path

import numpy as np
import pytest
from support import compose_config

from sasgen.run import ITR_METRIC, _params, end_of_run_message, run
from sasgen.tracking import MemorySink, Progress
from sasgen.tracking.mlflow_sink import MlflowSink, ui_address

ROOT = Path(__file__).resolve().parents[2]


def test_tracking_uri_defaults_to_mlflow_tracking_uri(monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert compose_config().tracking.uri == "sqlite:///mlflow.db"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://tracking.example:5000")
    assert compose_config().tracking.uri == "http://tracking.example:5000"
    # an explicit value still wins
    assert compose_config(["tracking.uri=sqlite:///x.db"]).tracking.uri == "sqlite:///x.db"


@pytest.mark.parametrize("algo", ["random", "map_elites", "cma_mae"])
def test_model_free_runs_log_no_surrogate_or_dsas_params(algo):
    params = _params(compose_config([f"algo={algo}", "domain=teleop"]))
    assert params["algo.name"] == algo and params["budget"] == 10_000
    assert not [k for k in params if k.startswith("surrogate")]
    for key in ("algo.inner_itrs", "algo.lr", "algo.grad_opt", "algo.zero_parent",
                "domain.downsample_dims", "eval.address", "eval.scheduler_file"):
        assert key not in params
    assert "domain.user_command" in params and "domain.search_archive.dims" in params
    if algo == "map_elites":
        assert "domain.map_elites.batch_size" in params and "algo.batch_size" not in params
        assert "algo.num_emitters" not in params
    else:
        assert "domain.map_elites.batch_size" not in params and "algo.batch_size" in params
    assert ("algo.num_emitters" in params) == (algo == "cma_mae")


def test_surrogate_runs_log_what_they_use():
    sas = _params(compose_config(["algo=sas", "domain=collab1", "eval=dask"]))
    assert sas["surrogate.model"] == "occupancy" and "algo.inner_itrs" in sas
    assert "algo.lr" not in sas and "algo.zero_parent" not in sas
    assert "domain.measures" in sas and "domain._target_" in sas
    assert "eval.n_workers" in sas  # a Dask run keeps its Dask settings
    dsas = _params(compose_config(["algo=dsas"]))
    assert {"algo.lr", "algo.grad_opt", "algo.zero_parent", "domain.downsample_dims"} <= set(dsas)
    assert not [k for k in dsas if k.startswith("domain.map_elites")]


def test_new_runs_carry_mlflow_context_tags(mlflow_uri):
    from mlflow.tracking import MlflowClient
    from mlflow.utils import mlflow_tags

    sink = MlflowSink(uri=mlflow_uri, experiment="context-tags", run_name="r")
    tags = MlflowClient(tracking_uri=mlflow_uri).get_run(sink.run_id).data.tags
    assert tags[mlflow_tags.MLFLOW_SOURCE_TYPE] == "LOCAL"
    assert tags[mlflow_tags.MLFLOW_SOURCE_NAME] and tags[mlflow_tags.MLFLOW_USER]
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    assert tags[mlflow_tags.MLFLOW_GIT_COMMIT] == head.stdout.strip()


def test_ui_address_of_runs_and_runs_tables(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cmd, url = ui_address("sqlite:///mlflow.db", "3", "abc")
    assert cmd == f"mlflow ui --backend-store-uri sqlite:///{tmp_path}/mlflow.db"
    assert url == "http://127.0.0.1:5000/#/experiments/3/runs/abc?workflowType=machine_learning"
    cmd, url = ui_address("http://host:5000/", "3")
    assert cmd is None and url == "http://host:5000/#/experiments/3?workflowType=machine_learning"


def test_end_of_run_message_names_the_run_and_how_to_open_it(tmp_path, mlflow_uri, caplog):
    cfg = compose_config(["algo=random", "domain=teleop", "budget=20", "algo.batch_size=10",
                          "progress=false", f"tracking.uri={mlflow_uri}",
                          "tracking.experiment=end-of-run"])
    mem = MemorySink()
    with caplog.at_level(logging.INFO, logger="sasgen"):
        result = run(cfg, output_dir=tmp_path / "run", extra_sinks=[mem])
    from mlflow.tracking import MlflowClient

    eid = MlflowClient(tracking_uri=mlflow_uri).get_run(result.run_id).info.experiment_id
    done = [r.getMessage() for r in caplog.records if r.getMessage().startswith("done:")]
    assert len(done) == 1
    text = done[0]
    assert "done: 20 evaluations (0 failed), QD-score" in text
    assert f"run folder: {tmp_path / 'run'}" in text
    assert f"MLflow run {result.run_id} in experiment 'end-of-run' (id {eid})" in text
    assert f"start the UI: mlflow ui --backend-store-uri {mlflow_uri}" in text
    assert f"http://127.0.0.1:5000/#/experiments/{eid}/runs/{result.run_id}?workflowType=machine_learning" in text
    # the metric step is the number of real evaluations; the outer iteration is a metric
    assert mem.series(ITR_METRIC) == [(0, 0.0), (10, 1.0), (20, 2.0)]
    assert "archive/qd_score_per_cell_range" in mem.metrics[-1][1]
    assert "archive/norm_qd_score" not in mem.metrics[-1][1]


def test_end_of_run_message_without_tracking():
    class Algo:
        evals, failed = 5, 1

    text = end_of_run_message(Algo(), {"archive/qd_score": 2.0, "archive/coverage": 0.5},
                              Path("/r"), [])
    assert text == "done: 5 evaluations (1 failed), QD-score 2.00, coverage 0.500\n  run folder: /r"


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_advances_per_evaluation_and_logs_above_it(monkeypatch):
    import sys

    term = _Tty()
    bar = Progress(total=10, desc="t", file=term)
    assert bar.active
    bar.advance(3)
    bar.advance(4)
    assert bar.n == 7
    bar.advance(100)  # never past the budget
    assert bar.n == 10
    bar.set(8, qd=1.5)
    assert bar.n == 8
    # A console log handler (Hydra's writes to stdout) goes through the bar while it is shown.
    out = _Tty()
    monkeypatch.setattr(sys, "stdout", out)
    handler = logging.StreamHandler(sys.stdout)
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        with bar.logging():
            assert handler not in root.handlers
            logging.getLogger("sasgen.test").warning("a line of its own")
            import warnings

            warnings.warn("a warning too", UserWarning, stacklevel=1)
        assert handler in root.handlers
    finally:
        root.removeHandler(handler)
    bar.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "a line of its own" and "UserWarning: a warning too" in lines[1]
    assert "a line of its own" not in term.getvalue() and "warning" not in term.getvalue()
    assert not Progress(total=10, file=io.StringIO()).active  # not a terminal: no bar


def test_chunked_local_evaluation_gives_the_batch_results():
    from sasgen.eval.local import LocalEvaluator

    cfg = compose_config(["domain=teleop"]).domain
    rng = np.random.default_rng(0)
    sols = np.asarray(cfg.x0, dtype=np.float64) + rng.normal(0.0, 0.02, size=(5, len(cfg.x0)))
    seeds = np.arange(100, 105)
    whole = LocalEvaluator(domain_cfg=cfg).evaluate(sols, seeds)
    seen: list[int] = []
    chunked = LocalEvaluator(domain_cfg=cfg, chunk_size=2)
    chunked.progress = seen.append  # the run's progress bar
    parts = chunked.evaluate(sols, seeds)
    assert seen == [2, 2, 1]
    assert [(r.ok, r.objective, tuple(r.measures)) for r in parts] == \
        [(r.ok, r.objective, tuple(r.measures)) for r in whole]
    with pytest.raises(ValueError, match="chunk_size"):
        LocalEvaluator(domain_cfg=cfg, chunk_size=0)
