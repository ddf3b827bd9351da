"""One MLflow parent run per Hydra multirun (`docs/libraries.md` §2.3).

``on_multirun_start`` creates a RUNNING parent run and exports its id in
``SASGEN_PARENT_RUN_ID`` (launcher workers spawned later inherit it) and writes it to
``<sweep dir>/mlflow_parent_run_id`` for launchers on other hosts (submitit). Every job's run
is created with ``mlflow.parentRunId`` set, so the MLflow UI nests the jobs under the sweep.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

__all__ = ["MlflowSweepCallback", "PARENT_RUN_FILE"]

PARENT_RUN_FILE = "mlflow_parent_run_id"
log = logging.getLogger("sasgen")


class MlflowSweepCallback(Callback):
    """Hydra callback that brackets a multirun with a parent MLflow run."""

    def __init__(self) -> None:
        self.parent_run_id: str | None = None
        self._uri: str | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from sasgen.tracking.sinks import PARENT_RUN_ENV

        if not config.tracking.enabled:
            return
        from sasgen.tracking.mlflow_sink import MlflowSink

        overrides = list(config.hydra.overrides.task)
        sink = MlflowSink(
            uri=str(config.tracking.uri),
            experiment=str(config.tracking.experiment),
            run_name=f"sweep {' '.join(overrides)}"[:250],
            tags={"sweep": "true", "sweep_dir": str(config.hydra.sweep.dir),
                  "hydra_overrides": " ".join(overrides)},
        )
        self.parent_run_id, self._uri = sink.run_id, str(config.tracking.uri)
        os.environ[PARENT_RUN_ENV] = sink.run_id
        sweep_dir = Path(str(config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_RUN_FILE).write_text(sink.run_id + "\n")
        log.info("sweep parent MLflow run %s", sink.run_id)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from sasgen.tracking.sinks import PARENT_RUN_ENV

        if self.parent_run_id is None:
            return
        from mlflow.tracking import MlflowClient

        client = MlflowClient(tracking_uri=self._uri)
        children = client.search_runs(
            [client.get_run(self.parent_run_id).info.experiment_id],
            filter_string=f"tags.mlflow.parentRunId = '{self.parent_run_id}'",
        )
        failed = [r for r in children if r.info.status != "FINISHED"]
        client.set_terminated(self.parent_run_id, status="FAILED" if failed else "FINISHED")
        os.environ.pop(PARENT_RUN_ENV, None)
