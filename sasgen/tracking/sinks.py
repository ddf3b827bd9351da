"""The sinks of one run's tracker, built from its config, and the sweep's parent run.

A run always writes its local record (``metrics.jsonl`` in its folder, from which a resume can
rebuild a lost MLflow run) and, with ``tracking.enabled``, an MLflow run. Inside a sweep the
Hydra callback (:mod:`sasgen.tracking.hydra_callback`) opens a parent run and hands its id to
the jobs through :data:`PARENT_RUN_ENV`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from sasgen.tracking.base import JsonlSink, Sink

__all__ = ["PARENT_RUN_ENV", "build_sinks"]

#: Environment variable through which a sweep's parent MLflow run reaches its jobs.
PARENT_RUN_ENV = "SASGEN_PARENT_RUN_ID"


def build_sinks(cfg: Any, output_dir: Path, run_id: str | None) -> list[Sink]:
    """The local JSONL record and, when tracking is on, the MLflow sink of a run.

    Args:
        cfg: The composed run config (``tracking``, ``algo``, ``domain``, ``seed``).
        output_dir: The run's folder (``metrics.jsonl`` goes there).
        run_id: The MLflow run to continue (a resumed run), or None for a new one.
    """
    sinks: list[Sink] = [JsonlSink(Path(output_dir) / "metrics.jsonl")]
    if cfg.tracking.enabled:
        from sasgen.tracking.mlflow_sink import MlflowSink

        name = cfg.tracking.run_name or f"{cfg.algo.name}-{cfg.domain.name}-s{cfg.seed}"
        sinks.append(
            MlflowSink(
                uri=str(cfg.tracking.uri),
                experiment=str(cfg.tracking.experiment),
                run_name=name,
                run_id=run_id,
                parent_run_id=os.environ.get(PARENT_RUN_ENV) or None,
                tags={"algo": cfg.algo.name, "domain": cfg.domain.name, "seed": str(cfg.seed)},
            )
        )
    return sinks
