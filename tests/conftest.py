"""Shared fixtures: Hydra composition through the compose API and a temporary MLflow store."""

from __future__ import annotations

import os

import pytest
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
