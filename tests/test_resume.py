"""Checkpoint and resume: a run killed with SIGKILL and resumed ends with the same archive."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from support import compose_config

from sasgen.checkpoint import CheckpointError, config_fingerprint, load_checkpoint, read_checkpoint
from sasgen.run import run

ROOT = Path(__file__).resolve().parents[1]
OVERRIDES = ["algo=map_elites", "domain=teleop", "budget=240", "seed=11", "progress=false"]


def _archive_frame(archive):
    df = pd.DataFrame(archive.data(return_type="pandas"))
    return df.sort_values("index").reset_index(drop=True)


def _checkpoint_itr(run_dir: Path) -> int:
    try:
        return read_checkpoint(run_dir)["algo"].itr
    except Exception:  # noqa: BLE001 - not written yet / being renamed
        return 0


def test_sigkill_then_resume_matches_uninterrupted(tmp_path, mlflow_uri):
    from mlflow.tracking import MlflowClient

    reference = run(compose_config(OVERRIDES + ["tracking.enabled=false"]),
                    output_dir=tmp_path / "ref")

    run_dir = tmp_path / "killed"
    common = OVERRIDES + [f"tracking.uri={mlflow_uri}", "tracking.experiment=resume-test"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "sasgen", *common, f"hydra.run.dir={run_dir}"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 600  # generous: a loaded machine starts the subprocess slowly
    while _checkpoint_itr(run_dir) < 3 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "run finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed_at = _checkpoint_itr(run_dir)
    assert 3 <= killed_at < 12 and not (run_dir / "DONE").exists()

    done = subprocess.run([sys.executable, "-m", "sasgen", *common, f"resume={run_dir}",
                           f"hydra.run.dir={tmp_path / 'resume_invocation'}"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (run_dir / "DONE").exists()
    resumed = pd.read_parquet(run_dir / "archive" / "final_archive.parquet")
    resumed = resumed.sort_values("index").reset_index(drop=True)
    pd.testing.assert_frame_equal(resumed, _archive_frame(reference.algorithm.final_archive),
                                  check_dtype=False)

    # One MLflow run, continued: one step per outer iteration 0..12 without gaps (the step is
    # the number of evaluations, 20 per MAP-Elites iteration), params logged once.
    client = MlflowClient(tracking_uri=mlflow_uri)
    exp = client.get_experiment_by_name("resume-test")
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 1 and runs[0].info.status == "FINISHED"
    steps = sorted({m.step for m in client.get_metric_history(runs[0].info.run_id, "evals/total")})
    assert steps == [20 * i for i in range(13)]
    itrs = {int(m.step): m.value for m in client.get_metric_history(runs[0].info.run_id, "outer_itr")}
    assert itrs == {20 * i: float(i) for i in range(13)}
    assert runs[0].data.tags["resumed_at_itr"] == str(killed_at)


def test_mismatched_or_corrupt_checkpoint_is_refused(tmp_path):
    cfg = compose_config(["algo=random", "budget=100", "progress=false", "tracking.enabled=false"])
    run(cfg, output_dir=tmp_path / "r")
    other = compose_config(["algo=random", "budget=100", "seed=99"])
    with pytest.raises(CheckpointError, match="different config"):
        load_checkpoint(tmp_path / "r", fingerprint=config_fingerprint(other))
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "checkpoint.pkl").write_bytes(b"not a pickle")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(tmp_path / "bad", fingerprint=config_fingerprint(cfg))
    with pytest.raises(CheckpointError, match="no checkpoint"):
        load_checkpoint(tmp_path / "nothing", fingerprint="x")
    # the volatile keys (tracking, progress, eval, resume) do not change the fingerprint
    moved = compose_config(["algo=random", "budget=100", "eval=dask", "tracking.uri=x"])
    assert config_fingerprint(moved) == config_fingerprint(cfg)
