"""Thread pools sized to the job (sasgen/threads.py)."""

from __future__ import annotations

import os

import pytest
import torch
from omegaconf import OmegaConf

from sasgen import threads as T

JOBLIB = OmegaConf.create({"_target_": "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
                           "n_jobs": 2})
SUBMITIT = OmegaConf.create({"_target_": "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher",
                             "cpus_per_task": 16})
BASIC = OmegaConf.create({"_target_": "hydra._internal.core_plugins.basic_launcher.BasicLauncher"})


def test_explicit_setting_wins():
    assert T.job_threads(3, launcher=JOBLIB, env={"SLURM_CPUS_PER_TASK": "8"}) == (3, "explicit")


def test_slurm_cpus_per_task_before_the_launcher():
    assert T.job_threads(None, launcher=SUBMITIT, env={"SLURM_CPUS_PER_TASK": "4"}) == (4, "slurm")


def test_launcher_share(monkeypatch):
    monkeypatch.setattr(T, "available_cpus", lambda: 8)
    monkeypatch.setattr(T, "busy_cpus", lambda: 0.0)  # a quiet machine
    assert T.job_threads(None, launcher=JOBLIB, env={}) == (4, "launcher")
    assert T.job_threads(None, launcher=OmegaConf.merge(JOBLIB, {"n_jobs": 16}), env={}) == (1, "launcher")
    assert T.job_threads(None, launcher=OmegaConf.merge(JOBLIB, {"n_jobs": -1}), env={}) == (1, "launcher")
    assert T.job_threads(None, launcher=SUBMITIT, env={}) == (8, "launcher")  # capped by the CPUs
    assert T.job_threads(None, launcher=BASIC, env={}) == (8, "cpus")  # sequential sweeps
    assert T.job_threads(None, launcher=None, env={}) == (8, "cpus")


def test_the_count_follows_the_load_at_the_start(monkeypatch):
    """With no setting, launcher or SLURM count, the job takes the CPUs other processes leave
    free when it starts (the archive does not depend on it: test_archive_is_independent...)."""
    monkeypatch.setattr(T, "available_cpus", lambda: 8)
    monkeypatch.setattr(T, "_cgroup_quota", lambda: None)
    for busy, want in [(0.0, (8, "cpus")), (0.4, (8, "cpus")), (1.2, (7, "load")),
                       (3.6, (4, "load")), (12.0, (1, "load")), (None, (8, "cpus"))]:
        monkeypatch.setattr(T, "busy_cpus", lambda b=busy: b)
        assert T.job_threads(None, launcher=None, env={}) == want, busy
    monkeypatch.setattr(T, "busy_cpus", lambda: 5.0)
    assert T.job_threads(2, launcher=None, env={}) == (2, "explicit")  # a setting wins
    assert T.job_threads(None, launcher=JOBLIB, env={}) == (4, "launcher")


def test_busy_cpus_from_two_reads_of_proc_stat(monkeypatch):
    """(1 − idle share of the jiffies between two reads) × the CPU count."""
    reads = iter([(1000, 600), (1400, 800)])  # 400 jiffies, 200 idle: half the CPUs busy
    monkeypatch.setattr(T, "_cpu_times", lambda stat, cpus: next(reads))
    monkeypatch.setattr(T, "_own_cpus", lambda: {0, 1, 2, 3})
    assert T.busy_cpus(window_s=0.0) == pytest.approx(2.0)
    monkeypatch.undo()
    assert T.busy_cpus(window_s=0.0, stat=T.Path("/nonexistent/stat")) is None
    measured = T.busy_cpus(window_s=0.05)
    assert measured is None or 0.0 <= measured <= (os.cpu_count() or 1)


def test_busy_cpus_counts_only_the_jobs_own_cpus(tmp_path, monkeypatch):
    """Load on CPUs outside the job's affinity set does not count; under a cgroup quota the
    load rule is off (the host's /proc/stat says nothing of the job's share)."""
    def stat(cpu2_busy: int) -> str:
        # cpu  user nice system idle iowait irq softirq steal
        return "\n".join(["cpu  0 0 0 0 0 0 0 0",
                          "cpu0 100 0 0 900 0 0 0 0", "cpu1 100 0 0 900 0 0 0 0",
                          f"cpu2 {cpu2_busy} 0 0 {1000 - cpu2_busy} 0 0 0 0",
                          "intr 5"]) + "\n"
    path = tmp_path / "stat"
    path.write_text(stat(0))
    assert T._cpu_times(path, {0, 1}) == (2000, 1800)
    assert T._cpu_times(path, {2}) == (1000, 1000)
    with pytest.raises(ValueError):
        T._cpu_times(path, {7})
    # 1,000 jiffies later: CPUs 0 and 1 idle throughout, CPU 2 busy throughout
    later = "\n".join(["cpu  0 0 0 0 0 0 0 0", "cpu0 100 0 0 1900 0 0 0 0",
                       "cpu1 100 0 0 1900 0 0 0 0", "cpu2 1000 0 0 1000 0 0 0 0"]) + "\n"
    reads = iter([stat(0), later])
    monkeypatch.setattr(T.Path, "read_text", lambda self: next(reads))
    monkeypatch.setattr(T, "_own_cpus", lambda: {0, 1})
    assert T.busy_cpus(window_s=0.0, stat=path) == 0.0  # the job's CPUs are idle
    reads = iter([stat(0), later])
    monkeypatch.setattr(T, "_own_cpus", lambda: {0, 1, 2})
    assert T.busy_cpus(window_s=0.0, stat=path) == pytest.approx(1.0)
    monkeypatch.undo()
    monkeypatch.setattr(T, "available_cpus", lambda: 8)
    monkeypatch.setattr(T, "busy_cpus", lambda: 5.0)
    monkeypatch.setattr(T, "_cgroup_quota", lambda: 8)
    assert T.job_threads(None, launcher=None, env={}) == (8, "cpus")


def test_available_cpus_reads_affinity_and_cgroup_quota(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    (tmp_path / "cpu.max").write_text("150000 100000\n")  # 1.5 CPUs -> 2
    assert T._cgroup_quota(tmp_path) == 2
    (tmp_path / "cpu.max").write_text("max 100000\n")
    assert T._cgroup_quota(tmp_path) is None
    monkeypatch.setattr(T, "_cgroup_quota", lambda: 2)
    assert T.available_cpus() == 2
    monkeypatch.setattr(T, "_cgroup_quota", lambda: None)
    assert T.available_cpus() == 4


def test_apply_threads_keeps_the_search_process_single_threaded(monkeypatch):
    """Whatever the job's thread count, torch and BLAS run one thread in the search process
    (a pool size would change the surrogate's rounding, so the archive); the count goes to
    the evaluation children's pool variables."""
    from threadpoolctl import threadpool_info, threadpool_limits

    before = torch.get_num_threads()
    for key in T._POOL_ENV:
        monkeypatch.delenv(key, raising=False)
    try:
        T.apply_threads(4)
        assert torch.get_num_threads() == 1
        assert all(p["num_threads"] == 1 for p in threadpool_info())
        assert all(os.environ[key] == "4" for key in T._POOL_ENV)
    finally:
        torch.set_num_threads(before)
        threadpool_limits(limits=before)


@pytest.mark.parametrize("value", [0, -2])
def test_bad_thread_count_is_a_config_error(value):
    from support import compose_config

    from sasgen.assembly import validate
    from sasgen.config import ConfigError

    cfg = compose_config([f"threads={value}"])
    with pytest.raises(ConfigError, match="threads"):
        validate(cfg)


@pytest.mark.parametrize("algo", ["sas", "dsas"])
def test_the_thread_count_does_not_change_a_surrogate_archive(tmp_path, algo):
    """A short SAS / DSAS run gives the same archive at threads=1 and threads=2 (the count
    sizes the evaluation children; the surrogate's training and inference stay on one
    thread, so their rounding does not follow the machine or the launcher)."""
    import pandas as pd
    from support import compose_config

    from sasgen.run import run

    def archive(threads):
        cfg = compose_config([f"algo={algo}", "domain=teleop", "budget=90", "seed=5",
                              f"threads={threads}", "algo.inner_itrs=15", "algo.initial_sols=40",
                              "surrogate.training.epochs=2", "surrogate.training.min_steps=40",
                              "surrogate.training.standardize_targets=true", "device=cpu",
                              "surrogate.inference.dtype=float32", "eval=local",
                              "progress=false", "tracking.enabled=false", "checkpoint=false"])
        result = run(cfg, output_dir=tmp_path / f"t{threads}")
        df = pd.DataFrame(result.algorithm.final_archive.data(return_type="pandas"))
        return df.sort_values("index").reset_index(drop=True)

    before = torch.get_num_threads()
    try:
        one, two = archive(1), archive(2)
    finally:
        torch.set_num_threads(before)
    assert len(one) > 20
    pd.testing.assert_frame_equal(one, two)
