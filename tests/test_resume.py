"""Checkpoint and resume: a run killed after k iterations and resumed ends with the same archives.

The save/load contract of every algorithm (in the style of Stable-Baselines3's save/load tests):
stop after ``k`` iterations with only the checkpoint left on disk, resume from it, and compare
with an uninterrupted run; plus a real SIGKILL of a ``python -m sasgen`` process (MAP-Elites).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from support import compose_config, interrupted_run

from sasgen.checkpoint import CheckpointError, config_fingerprint, load_checkpoint, read_checkpoint
from sasgen.run import run

ROOT = Path(__file__).resolve().parents[1]
OVERRIDES = ["algo=map_elites", "domain=teleop", "budget=240", "seed=11", "progress=false"]


def _archive_frame(archive):
    df = pd.DataFrame(archive.data(return_type="pandas"))
    return df.sort_values("index").reset_index(drop=True)


def _checkpoint_itr(run_dir: Path) -> int:
    try:
        return read_checkpoint(run_dir)["algo"]["itr"]
    except Exception:  # noqa: BLE001 - not written yet / being renamed
        return 0


_SURROGATE = ["algo.num_emitters=1", "algo.batch_size=4", "algo.inner_itrs=2",
              "algo.initial_sols=10", "surrogate.training.epochs=2", "device=cpu"]
#: Tiny settings per algorithm: 40 evaluations in at least four iterations.
ALGOS = {
    "random": ["algo=random", "algo.batch_size=10"],
    "map_elites": ["algo=map_elites", "domain.map_elites.batch_size=10"],
    "cma_mae": ["algo=cma_mae", "algo.num_emitters=2", "algo.batch_size=5"],
    "sas": ["algo=sas", *_SURROGATE],
    "dsas": ["algo=dsas", *_SURROGATE],
    # the retrain of iteration 3 on runs in a second process (algo.pipeline)
    "dsas_pipeline": ["algo=dsas", *_SURROGATE, "algo.pipeline=process"],
}
KILL_AT = 2


@pytest.mark.parametrize("name", list(ALGOS))
def test_resume_after_k_iterations_matches_uninterrupted(tmp_path, name):
    overrides = ["domain=teleop", "budget=40", "seed=5", "progress=false",
                 "tracking.enabled=false", "eval.isolation=none", *ALGOS[name]]
    reference = run(compose_config(overrides), output_dir=tmp_path / "ref").algorithm

    run_dir = tmp_path / "killed"
    # The process ends here: only the checkpoint on disk goes on.
    interrupted_run(compose_config(overrides), run_dir, iterations=KILL_AT)

    resumed = run(compose_config(overrides + [f"resume={run_dir}"]),
                  output_dir=tmp_path / "unused").algorithm
    assert reference.itr > KILL_AT, "the run must go on after the kill for the test to mean much"
    assert (resumed.itr, resumed.evals) == (reference.itr, reference.evals)
    assert reference.evals == 40
    pd.testing.assert_frame_equal(_archive_frame(resumed.final_archive),
                                  _archive_frame(reference.final_archive))
    if reference.search_archive is not None:
        pd.testing.assert_frame_equal(_archive_frame(resumed.search_archive),
                                      _archive_frame(reference.search_archive))
    written = pd.read_parquet(run_dir / "archive" / "final_archive.parquet")
    pd.testing.assert_frame_equal(written.sort_values("index").reset_index(drop=True),
                                  _archive_frame(reference.final_archive), check_dtype=False)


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
    import psutil

    children = psutil.Process(proc.pid).children(recursive=True)  # its evaluation processes
    assert children
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # A SIGKILL leaves the run no chance to shut its pool down: the children end themselves.
    gone, alive = psutil.wait_procs(children, timeout=15)
    assert not alive, [c.cmdline() for c in alive]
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


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["ctrl-c", "sigterm"])
def test_interrupt_ends_with_one_line_and_its_resume_command_finishes_the_run(
        tmp_path, mlflow_uri, sig, status):
    """Ctrl-C / SIGTERM mid-run: exit 128 + signal, one line naming the iteration reached, the
    KILLED MLflow run and the resume command; that command, run as printed, writes into the
    run's own folder (no second one) and ends with the uninterrupted run's archive."""
    import shlex

    from mlflow.tracking import MlflowClient

    reference = run(compose_config(OVERRIDES + ["tracking.enabled=false"]),
                    output_dir=tmp_path / "ref")
    experiment = f"interrupt-{sig.name}"
    common = OVERRIDES + [f"tracking.uri={mlflow_uri}", f"tracking.experiment={experiment}"]
    work = tmp_path / "cwd"
    work.mkdir()
    run_dir = work / "outputs" / "the-run"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "sasgen", *common, "hydra.run.dir=outputs/the-run"],
                            cwd=work, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.time() + 600
    while _checkpoint_itr(run_dir) < 3 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "run finished before it could be interrupted"
    os.kill(proc.pid, sig)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == status, stderr[-3000:]
    assert "Traceback" not in stderr
    (line,) = [x for x in stderr.splitlines() if x.startswith("sasgen:")]
    client = MlflowClient(tracking_uri=mlflow_uri)
    (tracked,) = client.search_runs([client.get_experiment_by_name(experiment).experiment_id])
    assert tracked.info.status == "KILLED"
    stopped_at = _checkpoint_itr(run_dir)
    assert line.startswith(f"sasgen: {sig.name}: stopped after outer iteration {stopped_at} ")
    assert f"MLflow run {tracked.info.run_id} marked KILLED" in line
    command = shlex.split(line.split("resume with: ", 1)[1])
    assert command == ["python", "-m", "sasgen", *common, f"resume={run_dir}"]

    done = subprocess.run([sys.executable, *command[1:]], cwd=work, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert sorted(p.name for p in (work / "outputs").iterdir()) == ["the-run"]  # no new folder
    assert (run_dir / "DONE").exists()
    resumed = pd.read_parquet(run_dir / "archive" / "final_archive.parquet")
    pd.testing.assert_frame_equal(resumed.sort_values("index").reset_index(drop=True),
                                  _archive_frame(reference.algorithm.final_archive),
                                  check_dtype=False)
    assert client.get_run(tracked.info.run_id).info.status == "FINISHED"
    log_text = (run_dir / "sasgen.log").read_text()
    assert log_text.count("done: 240 evaluations") == 1 and "resuming" in log_text
