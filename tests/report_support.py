"""Helpers of the report and inspect tests: tiny runs in a temporary MLflow store (importable
from any test module: ``pythonpath = ["tests"]`` in pyproject)."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from sasgen.config import register_configs

os.environ.setdefault("MLFLOW_SQLALCHEMYSTORE_POOLCLASS", "NullPool")
os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")

CONF_DIR = str(Path(__file__).resolve().parents[1] / "sasgen" / "conf")
register_configs()

#: The report experiment: random and CMA-MAE on teleop, seeds 1 and 2, 40 evaluations.
REPORT_EXPERIMENT = "report-test"
#: Tiny-run overrides per algorithm (two outer iterations of 20 evaluations each).
ALGO_OVERRIDES = {
    "random": ["algo=random", "algo.batch_size=20"],
    "cma_mae": ["algo=cma_mae", "algo.num_emitters=2", "algo.batch_size=10"],
}


def compose_config(overrides: list[str]) -> DictConfig:
    """``conf/config.yaml`` composed with overrides, as ``python -m sasgen`` would."""
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@dataclasses.dataclass
class Store:
    """A temporary MLflow store and the job runs in it.

    Attributes:
        root: Temporary folder (store, artifacts, run directories).
        uri: Tracking URI.
        runs: ``(algo, domain, seed) -> run id`` of the report experiment.
        collab_run: Run id of a tiny random run on collab1 (experiment ``replay-collab``).
    """

    root: Path
    uri: str
    runs: dict[tuple[str, str, int], str]
    collab_run: str

    def client(self):
        from mlflow.tracking import MlflowClient

        return MlflowClient(tracking_uri=self.uri)


def tiny_run(uri: str, experiment: str, out: Path, overrides: list[str]) -> str:
    """Runs one tiny experiment in-process and returns its MLflow run id."""
    from sasgen.run import run

    cfg = compose_config(overrides + [f"tracking.uri={uri}", f"tracking.experiment={experiment}",
                                      "progress=false", "checkpoint=false"])
    return run(cfg, output_dir=out).run_id


def ensure_experiment(uri: str, name: str, artifacts: Path) -> None:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    if client.get_experiment_by_name(name) is None:
        client.create_experiment(name, artifact_location=artifacts.as_uri())


def png_is_nontrivial(path: Path, *, min_size: tuple[int, int] = (200, 150)) -> bool:
    """A readable PNG of at least ``min_size`` pixels that is not a single flat colour."""
    import numpy as np
    from PIL import Image

    with Image.open(path) as im:
        if im.format != "PNG" or im.size[0] < min_size[0] or im.size[1] < min_size[1]:
            return False
        arr = np.asarray(im.convert("RGB"), dtype=np.float64)
    return bool(arr.std() > 5.0 and len(np.unique(arr.reshape(-1, 3), axis=0)) > 20)
