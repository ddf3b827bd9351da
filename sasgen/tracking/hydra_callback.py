"""One MLflow parent run per Hydra multirun (`docs/libraries.md` §2.3).

``on_multirun_start`` creates a RUNNING parent run and exports its id in
``SASGEN_PARENT_RUN_ID`` (launcher workers spawned later inherit it) and writes it to
``<sweep dir>/mlflow_parent_run_id`` for launchers on other hosts (submitit). Every job's run
is created with ``mlflow.parentRunId`` set, so the MLflow UI nests the jobs under the sweep.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

__all__ = ["MlflowSweepCallback", "PARENT_RUN_FILE", "sweep_summary"]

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
        print(sweep_summary(Path(str(config.hydra.sweep.dir))), flush=True)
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


def _last_metrics(run_dir: Path) -> dict[str, float]:
    path = run_dir / "metrics.jsonl"
    if not path.exists():
        return {}
    lines = [line for line in path.read_text().splitlines() if line.strip()]
    try:
        return json.loads(lines[-1]) if lines else {}
    except json.JSONDecodeError:  # a line cut by a kill
        return json.loads(lines[-2]) if len(lines) > 1 else {}


def sweep_summary(sweep_dir: Path) -> str:
    """The lines a sweep ends with: one per job (its folder under ``sweep_dir``), with its
    overrides, final QD-score, coverage, time and status, read from the job's own record
    (``metrics.jsonl``, ``DONE``), so that every launcher and a sweep without tracking show it.
    """
    import yaml

    jobs = []
    for job_dir in sorted(p for p in Path(sweep_dir).iterdir() if (p / ".hydra").is_dir()):
        overrides_file = job_dir / ".hydra" / "overrides.yaml"
        overrides = yaml.safe_load(overrides_file.read_text()) if overrides_file.exists() else []
        num = job_dir.name.split("_", 1)[0]
        jobs.append((int(num) if num.isdigit() else len(jobs), job_dir, overrides or []))
    if not jobs:
        return f"sweep: no job folders in {sweep_dir}"
    lines, finished = [], 0
    for num, job_dir, overrides in sorted(jobs, key=lambda j: j[0]):
        m = _last_metrics(job_dir)
        done = (job_dir / "DONE").exists()
        finished += done
        status = "FINISHED" if done else ("STOPPED" if m else "FAILED")
        if m:
            result = (f"QD-score {m.get('archive/qd_score', float('nan')):.2f}, coverage "
                      f"{m.get('archive/coverage', float('nan')):.3f}, "
                      f"{int(m.get('evals/total', 0)):,} evaluations, "
                      f"{m.get('time/total_s', float('nan')):.0f} s")
        else:
            result = "no outer iteration finished"
        lines.append(f"  #{num} {' '.join(overrides)}: {result}, {status}")
    head = (f"sweep: {len(jobs)} job{'s' if len(jobs) != 1 else ''}, {finished} finished "
            f"({sweep_dir})")
    return "\n".join([head, *lines])
