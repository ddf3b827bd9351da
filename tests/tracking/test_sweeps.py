"""Sweeps: one MLflow parent run per multirun, children nested; parallel writers on sqlite."""

from __future__ import annotations

import multiprocessing as mp
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("launcher", [
    ["hydra/launcher=local_parallel"],
    # submitit's local executor: the same pickled-job path as the SLURM preset, minus sbatch
    ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"],
], ids=["joblib", "submitit"])
def test_multirun_creates_parent_with_two_children(tmp_path, launcher):
    from mlflow.tracking import MlflowClient

    from sasgen.threads import available_cpus

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    cmd = [sys.executable, "-m", "sasgen", "-m", *launcher,
           "algo=random", "domain=teleop", "seed=1,2", "budget=30", "progress=false",
           f"tracking.uri={uri}", "tracking.experiment=sweep-test",
           f"hydra.sweep.dir={tmp_path / 'multi'}"]
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_NUM_THREADS", "SLURM_CPUS_PER_TASK")}
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name("sweep-test")
    runs = client.search_runs([exp.experiment_id])
    parents = [r for r in runs if r.data.tags.get("sweep") == "true"]
    assert len(parents) == 1 and parents[0].info.status == "FINISHED"
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert sorted(r.data.tags["seed"] for r in children) == ["1", "2"]
    assert all(r.info.status == "FINISHED" for r in children)
    assert all("seed=" in r.data.tags["hydra_overrides"] for r in children)
    # Thread pools sized to the job's share: joblib runs 2 jobs side by side (n_jobs=2), so
    # each gets available // 2; submitit gives cpus_per_task (unset = 1).
    expected = max(1, available_cpus() // 2) if launcher[0].endswith("local_parallel") else 1
    assert [r.data.tags["threads"] for r in children] == [str(expected)] * 2
    assert all(r.data.tags["threads_source"] == "launcher" for r in children)
    assert (tmp_path / "multi" / "mlflow_parent_run_id").read_text().strip() == parents[0].info.run_id
    # The closing summary: one line per job, in job order, with its result and status.
    summary = proc.stdout[proc.stdout.index("sweep: 2 jobs, 2 finished"):].splitlines()[1:3]
    qd = {r.data.tags["seed"]: r.data.metrics["archive/qd_score"] for r in children}
    for num, seed in enumerate(("1", "2")):
        assert summary[num].startswith(f"  #{num} algo=random domain=teleop seed={seed} ")
        assert f"QD-score {qd[seed]:.2f}" in summary[num] and summary[num].endswith("FINISHED")


def test_slurm_preset_composes_to_the_submitit_slurm_launcher():
    from hydra import compose, initialize_config_dir
    from support import CONF_DIR

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["hydra/launcher=slurm_cpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.cpus_per_task, launcher.tasks_per_node, launcher.nodes) == (16, 1, 1)
    assert launcher.timeout_min == 1440 and launcher.mem_gb == 32


def _writer(uri: str, k: int) -> None:
    from sasgen.tracking.base import Tracker
    from sasgen.tracking.mlflow_sink import MlflowSink

    os.environ["MLFLOW_SQLALCHEMYSTORE_POOLCLASS"] = "NullPool"
    tracker = Tracker([MlflowSink(uri=uri, experiment="parallel", run_name=f"w{k}")])
    tracker.log_params({f"p{i}": i for i in range(50)})
    for step in range(60):
        tracker.log_metrics({"archive/qd_score": float(step), "evals/total": step * 10.0}, step=step)
    tracker.finish("FINISHED")


@pytest.mark.slow
def test_parallel_writers_do_not_fail_on_locks(tmp_path):
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(uri, k)) for k in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(300)
    assert [p.exitcode for p in procs] == [0, 0, 0, 0]
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name("parallel")
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 4
    for r in runs:
        assert len(client.get_metric_history(r.info.run_id, "archive/qd_score")) == 60
