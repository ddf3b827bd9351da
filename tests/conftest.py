"""Shared fixtures: Hydra composition through the compose API, a temporary MLflow store, and the
tiny runs in it that the report and inspect tests read back."""

from __future__ import annotations

import os

import pytest
from report_support import ALGO_OVERRIDES, REPORT_EXPERIMENT, Store, ensure_experiment, tiny_run
from support import compose_config

os.environ.setdefault("MLFLOW_SQLALCHEMYSTORE_POOLCLASS", "NullPool")
os.environ.setdefault("OMP_NUM_THREADS", "1")
# Checkpoints are signed with a per-user key (sasgen/checkpoint.py); tests, and the runs they
# start in subprocesses, use one of their own instead of the developer's.
# The key's folder goes when the session ends (its subprocess runs have ended by then).
if "SASGEN_CHECKPOINT_KEY" not in os.environ:
    import atexit
    import shutil
    import tempfile

    _key_dir = tempfile.mkdtemp(prefix="sasgen-key-")
    atexit.register(shutil.rmtree, _key_dir, ignore_errors=True)
    os.environ["SASGEN_CHECKPOINT_KEY"] = os.path.join(_key_dir, "checkpoint.key")


@pytest.fixture(scope="session")
def mlflow_uri(tmp_path_factory) -> str:
    """One temporary sqlite store per session (each new DB costs 1-2 s of migrations)."""
    return f"sqlite:///{tmp_path_factory.mktemp('mlflow')}/mlflow.db"


@pytest.fixture
def compose_cfg():
    return compose_config


@pytest.fixture(scope="session")
def store(tmp_path_factory, mlflow_uri) -> Store:
    """Random and CMA-MAE on teleop (seeds 1, 2, budget 40) plus one collab1 random run.

    Uses the session's temporary sqlite store (``mlflow_uri``, one database per session); the
    report tests (``tests/report/``) and the inspect tests (``tests/inspect/``) share it.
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
