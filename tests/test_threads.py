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
    assert T.job_threads(None, launcher=JOBLIB, env={}) == (4, "launcher")
    assert T.job_threads(None, launcher=OmegaConf.merge(JOBLIB, {"n_jobs": 16}), env={}) == (1, "launcher")
    assert T.job_threads(None, launcher=OmegaConf.merge(JOBLIB, {"n_jobs": -1}), env={}) == (1, "launcher")
    assert T.job_threads(None, launcher=SUBMITIT, env={}) == (8, "launcher")  # capped by the CPUs
    assert T.job_threads(None, launcher=BASIC, env={}) == (8, "cpus")  # sequential sweeps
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


def test_apply_threads_sizes_torch_and_blas():
    from threadpoolctl import threadpool_info

    before = torch.get_num_threads()
    try:
        T.apply_threads(1)
        assert torch.get_num_threads() == 1
        assert all(p["num_threads"] == 1 for p in threadpool_info())
    finally:
        T.apply_threads(before)


@pytest.mark.parametrize("value", [0, -2])
def test_bad_thread_count_is_a_config_error(value):
    from support import compose_config

    from sasgen.config import ConfigError, validate

    cfg = compose_config([f"threads={value}"])
    with pytest.raises(ConfigError, match="threads"):
        validate(cfg)
