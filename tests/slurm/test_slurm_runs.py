"""Two runs through a real (single-node) SLURM cluster: a Hydra multirun whose jobs submitit
submits with sbatch, and ``eval=slurm`` (Dask workers as SLURM jobs through dask-jobqueue).
Both skip where no SLURM answers (the ``slurm`` fixture, ``.ci/slurm_up.sh``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
from support import compose_config

from sasgen.run import run

ROOT = Path(__file__).resolve().parents[2]
# One fixed-seed run, evaluated in two places.
RUN = ["algo=cma_mae", "domain=teleop", "seed=3", "budget=60", "tracking.enabled=false",
       "progress=false", "checkpoint=false", "threads=1"]


def final_archive(overrides: list[str], out: Path) -> pd.DataFrame:
    """The final archive of ``RUN`` with ``overrides``, rows sorted by cell index."""
    result = run(compose_config([*RUN, *overrides]), output_dir=out)
    df = pd.DataFrame(result.algorithm.final_archive.data(return_type="pandas"))
    return df.sort_values("index").reset_index(drop=True)


def test_multirun_on_slurm_nests_both_seeds_under_one_parent(slurm, tmp_path):
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    sweep = tmp_path / "multi"
    # The slurm_cpu preset, sized for the test node: one CPU and 1 GB per job.
    cmd = [sys.executable, "-m", "sasgen", "-m", "hydra/launcher=slurm_cpu",
           "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1",
           "hydra.launcher.timeout_min=5", "algo=random", "domain=teleop", "seed=1,2",
           "budget=20", "progress=false", f"tracking.uri={uri}",
           "tracking.experiment=slurm-sweep", f"hydra.sweep.dir={sweep}"]
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    client = MlflowClient(tracking_uri=uri)
    runs = client.search_runs([client.get_experiment_by_name("slurm-sweep").experiment_id])
    parents = [r for r in runs if r.data.tags.get("sweep") == "true"]
    assert [p.info.status for p in parents] == ["FINISHED"]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert sorted((r.data.tags["seed"], r.info.status) for r in children) == [
        ("1", "FINISHED"), ("2", "FINISHED")]
    # Each job ran under SLURM: submitit's per-job folders, named by the SLURM job id, and the
    # job's CPUs read from SLURM_CPUS_PER_TASK.
    assert len(list((sweep / ".submitit").glob("*/*_result.pkl"))) == 2
    assert [r.data.tags["threads"] for r in children] == ["1", "1"]


def test_dask_workers_as_slurm_jobs_give_the_local_archive(slurm, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the workers' SLURM logs (slurm-<jobid>.out) land here
    local = final_archive(["eval=local"], tmp_path / "local")
    got = final_archive(["eval=slurm", "eval.jobs=2", "eval.memory=1GB",
                         "eval.walltime=00:10:00", "eval.wait_s=120"], tmp_path / "dask")
    assert len(local) > 0
    pd.testing.assert_frame_equal(got, local)
    assert len(list(tmp_path.glob("slurm-*.out"))) == 2  # two worker jobs ran
