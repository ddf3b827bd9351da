"""Shared fixtures: Hydra composition through the compose API and a temporary MLflow store."""

from __future__ import annotations

import os

import pytest
from support import compose_config

os.environ.setdefault("MLFLOW_SQLALCHEMYSTORE_POOLCLASS", "NullPool")
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def mlflow_uri(tmp_path_factory) -> str:
    """One temporary sqlite store per session (each new DB costs 1-2 s of migrations)."""
    return f"sqlite:///{tmp_path_factory.mktemp('mlflow')}/mlflow.db"


@pytest.fixture
def compose_cfg():
    return compose_config
