"""``eval.cluster`` (Dask workers as SLURM jobs): its settings are checked, naming the key, and
become the SLURM job script; none of this needs SLURM."""

from __future__ import annotations

import inspect

import pytest
from hydra.errors import ConfigCompositionException
from support import compose_config

from sasgen.assembly import validate
from sasgen.config import ConfigError, EvalConfig


def test_the_slurm_preset_is_dask_with_a_slurm_cluster():
    e = compose_config(["eval=slurm"]).eval
    assert (str(e.kind), str(e.cluster)) == ("dask", "slurm")
    assert compose_config(["eval=dask"]).eval.cluster is None
    validate(compose_config(["eval=slurm"]))
    from sasgen.eval.dask import DaskEvaluator

    params = inspect.signature(DaskEvaluator).parameters
    for key in ("cluster", "jobs", "cores", "memory", "walltime", "queue", "wait_s"):
        assert params[key].default == getattr(EvalConfig, key), key


def test_an_unknown_cluster_fails_at_composition_naming_the_key():
    with pytest.raises(ConfigCompositionException) as info:
        compose_config(["eval=dask", "eval.cluster=pbs"])
    assert "eval.cluster" in f"{info.value} {info.value.__cause__}"


@pytest.mark.parametrize("overrides, key", [
    (["eval=local", "eval.cluster=slurm"], "eval.cluster"),
    (["eval=slurm", "eval.address=tcp://10.0.0.1:8786"], "eval.cluster"),
    (["eval=slurm", "eval.scheduler_file=s.json"], "eval.cluster"),
    (["eval=slurm", "eval.n_workers=4"], "eval.n_workers"),
    (["eval=slurm", "eval.jobs=0"], "eval.jobs"),
    (["eval=slurm", "eval.cores=0"], "eval.cores"),
    (["eval=slurm", "eval.memory=lots"], "eval.memory"),
    (["eval=slurm", "eval.walltime=1h"], "eval.walltime"),
    (["eval=slurm", "eval.queue= "], "eval.queue"),
    (["eval=slurm", "eval.wait_s=0"], "eval.wait_s"),
])
def test_bad_cluster_settings_name_the_key(overrides, key):
    with pytest.raises(ConfigError, match=f"invalid config: {key}:"):
        validate(compose_config(overrides))


def test_the_settings_become_the_job_script():
    """Each job: ``cores`` single-threaded workers (as the LocalCluster's), the quiet worker
    config in its environment, the scheduler on ``host``."""
    from sasgen.eval.dask import _QUIET, _slurm_cluster

    cluster = _slurm_cluster(host="127.0.0.1", dashboard_address="127.0.0.1:0",
                             worker_config=_QUIET, cores=3, memory="3GB", walltime="02:00:00",
                             queue="cpu")
    try:
        script = cluster.job_script()
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    finally:
        cluster.close()
    for line in ("#SBATCH --cpus-per-task=3", "#SBATCH -t 02:00:00", "#SBATCH -p cpu",
                 "#SBATCH -J sasgen-dask", "export DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False"):
        assert line in script
    assert "--nthreads 1" in script and "--nworkers 3" in script
