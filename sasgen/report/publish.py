"""Logging report outputs as a new MLflow run of the experiment they describe."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from sasgen.report.runs import REPORT_TAG

__all__ = ["log_report_run"]


def log_report_run(
    client,
    *,
    experiment_id: str,
    files: Sequence[str | os.PathLike],
    name: str = "report",
    kind: str = "qd",
    artifact_dir: str = "report",
    tags: Mapping[str, str] | None = None,
    params: Mapping[str, object] | None = None,
) -> str:
    """Creates a FINISHED run tagged ``sasgen.report=true`` holding ``files`` as artifacts.

    Report runs are never read back as job runs (:func:`sasgen.report.runs.fetch_runs`).

    Args:
        client: An ``MlflowClient``.
        experiment_id: The experiment the report describes.
        files: Files to log (their base names are kept).
        name: Run name.
        kind: Value of the ``report.kind`` tag (``qd``, ``surrogate_table``).
        artifact_dir: Artifact folder of the files.
        tags: Extra tags.
        params: Params (the report settings).

    Returns:
        The new run id.
    """
    from mlflow.entities import Param, RunTag

    all_tags = {REPORT_TAG: "true", "report.kind": kind, **dict(tags or {})}
    run = client.create_run(experiment_id, run_name=name, tags=all_tags)
    run_id = run.info.run_id
    status = "FAILED"
    try:
        if params:
            items = [Param(k, str(v)[:6000]) for k, v in params.items()]
            client.log_batch(run_id, params=items, tags=[RunTag(k, v) for k, v in all_tags.items()])
        for f in files:
            f = Path(f)
            if f.is_dir():
                client.log_artifacts(run_id, str(f), f"{artifact_dir}/{f.name}")
            else:
                client.log_artifact(run_id, str(f), artifact_dir)
        status = "FINISHED"
    finally:
        client.set_terminated(run_id, status=status)
    return run_id
