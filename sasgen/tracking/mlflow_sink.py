"""MLflow sink (`ecosystem.md` §2): sqlite store, params once, metrics with explicit steps."""

from __future__ import annotations

import math
import os
import warnings
from typing import Any

from sasgen.tracking.base import Sink

__all__ = ["MlflowSink"]

_MAX_PARAM_LEN = 6000


class MlflowSink(Sink):
    """Logs to one MLflow run through ``MlflowClient`` (no fluent global state).

    Args:
        uri: Tracking URI (default store: ``sqlite:///mlflow.db`` in the launch directory).
        experiment: Experiment name (created if missing).
        run_name: Display name of a new run.
        run_id: Continue this run (resume) instead of creating one.
        parent_run_id: Nest the new run under this (sweep) run.
        tags: Tags of a new run.
    """

    def __init__(
        self,
        *,
        uri: str,
        experiment: str,
        run_name: str | None = None,
        run_id: str | None = None,
        parent_run_id: str | None = None,
        tags: dict[str, str] | None = None,
    ) -> None:
        warnings.filterwarnings("ignore", message=".*noload.*")
        from mlflow.tracking import MlflowClient

        self.client = MlflowClient(tracking_uri=uri)
        if run_id is not None:
            self.run_id = run_id
            self.client.update_run(run_id, status="RUNNING")
            return
        exp = self.client.get_experiment_by_name(experiment)
        exp_id = exp.experiment_id if exp is not None else self.client.create_experiment(experiment)
        all_tags = dict(tags or {})
        if parent_run_id:
            all_tags["mlflow.parentRunId"] = parent_run_id
        run = self.client.create_run(exp_id, run_name=run_name, tags=all_tags)
        self.run_id = run.info.run_id
        self.experiment_id = exp_id

    def log_params(self, params: dict[str, Any]) -> None:
        from mlflow.entities import Param

        items = [Param(k, str(v)[:_MAX_PARAM_LEN]) for k, v in params.items()]
        for i in range(0, len(items), 100):
            self.client.log_batch(self.run_id, params=items[i : i + 100])

    def set_tags(self, tags: dict[str, str]) -> None:
        from mlflow.entities import RunTag

        self.client.log_batch(self.run_id, tags=[RunTag(k, v) for k, v in tags.items()])

    def log_metrics(self, metrics: dict[str, float], step: int) -> None:
        import time

        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        items = [Metric(k, v, ts, step) for k, v in metrics.items() if math.isfinite(v)]
        if items:
            self.client.log_batch(self.run_id, metrics=items)

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        path = os.fspath(path)
        if os.path.isdir(path):
            self.client.log_artifacts(self.run_id, path, artifact_path)
        else:
            self.client.log_artifact(self.run_id, path, artifact_path)

    def finish(self, status: str) -> None:
        self.client.set_terminated(self.run_id, status=status)
