"""Fixtures of the report tests: a temporary MLflow store with a handful of tiny runs."""

from __future__ import annotations

import pytest
from report_support import ALGO_OVERRIDES, REPORT_EXPERIMENT, Store, ensure_experiment, tiny_run


@pytest.fixture(scope="session")
def store(tmp_path_factory, mlflow_uri) -> Store:
    """Random and CMA-MAE on teleop (seeds 1, 2, budget 40) plus one collab1 random run.

    Uses the session's temporary sqlite store (``mlflow_uri``, one database per session).
    """
    root = tmp_path_factory.mktemp("report-store")
    uri = mlflow_uri
    ensure_experiment(uri, REPORT_EXPERIMENT, root / "artifacts")
    runs = {}
    for algo, extra in ALGO_OVERRIDES.items():
        for seed in (1, 2):
            runs[(algo, "teleop", seed)] = tiny_run(
                uri, REPORT_EXPERIMENT, root / f"{algo}_s{seed}",
                extra + ["domain=teleop", f"seed={seed}", "budget=40"])
    ensure_experiment(uri, "replay-collab", root / "artifacts-collab")
    collab = tiny_run(uri, "replay-collab", root / "collab",
                      ["algo=random", "algo.batch_size=6", "domain=collab1", "seed=3",
                       "budget=6"])
    return Store(root=root, uri=uri, runs=runs, collab_run=collab)
