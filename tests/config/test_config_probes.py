"""Bad input fails before any work, naming its key (issue: reliability probes).

Each probe is composed through Hydra and validated as ``run`` does it (``check_services``:
tracking server and Dask scheduler reachability, a few seconds each). ``run`` validates before
it creates an MLflow run, a folder or an evaluator; the subprocess test checks the CLI side:
one line, exit status 2, no traceback, no run in the store.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra.errors import ConfigCompositionException
from support import compose_config

from sasgen.assembly import validate
from sasgen.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]

PROBES = [
    (["eval=dask", "eval.address=tcp://127.0.0.1:1"], "eval.address"),
    (["eval=dask", "eval.address=notanaddress"], "eval.address"),
    (["eval=dask", "eval.scheduler_file=/nonexistent/s.json"], "eval.scheduler_file"),
    (["eval.n_workers=0"], "eval.n_workers"),
    (["eval.timeout_s=-1"], "eval.timeout_s"),
    (["eval.timeout_retry_factor=-1"], "eval.timeout_retry_factor"),
    (["eval.chunk_size=0"], "eval.chunk_size"),
    (["domain.map_elites.sigma=[-0.01]"], "domain.map_elites.sigma"),
    (["domain.reg_coeff=nan"], "domain.reg_coeff"),
    (["domain.reg_coeff=-1"], "domain.reg_coeff"),
    (["domain.x0=[0.6,0.05,0.6,0.05,0,0,0,0,nan]"], "domain.x0"),
    (["domain.waypoint_start=[0.41]"], "domain.waypoint_start"),
    (["domain.num_waypoints=4"], "domain.num_waypoints"),
    (["domain.max_time=0"], "domain.max_time"),
    (["domain=collab1", "domain.human_vel_coeff=0"], "domain.human_vel_coeff"),
    (["domain=collab1", "domain.repair.safety_time_limit_s=0"],
     "domain.repair.safety_time_limit_s"),
    (["domain=collab1", "domain.repair.node_limit=0"], "domain.repair.node_limit"),
    (["domain=collab1", "domain.repair.node_limit=-5"], "domain.repair.node_limit"),
    (["domain=collab1", "domain.repair.node_limit=1.5"], "domain.repair.node_limit"),
    (["domain=collab1", "domain.final_archive.dims=[27,65,3]",
      "domain.final_archive.ranges=[[0.0,1.0],[0.0,1.0],[0.0,1.0]]"], "domain.final_archive.dims"),
    (["algo._target_=nosuch"], "algo._target_"),
    (["algo._target_=nosuch.module.Algo"], "algo._target_"),
    (["algo=sas", "algo.unknown_key=1"], "algo.unknown_key"),
    (["algo=dsas", "algo.lr=-1"], "algo.lr"),
    (["algo=sas", "algo.inner_itrs=0"], "algo.inner_itrs"),
    (["algo=sas", "surrogate.training.lr=0"], "surrogate.training.lr"),
    (["algo=sas", "surrogate.training.min_steps=-3"], "surrogate.training.min_steps"),
    (["seed=-1"], "seed"),
    (["budget=-5"], "budget"),
    (["threads=0"], "threads"),
    (["tracking.uri=http://127.0.0.1:1"], "tracking.uri"),
    (["tracking.uri=foo://bar"], "tracking.uri"),
    (["tracking.uri=file:///tmp/mlruns"], "tracking.uri"),
    (["tracking.uri=sqlite:////nonexistent/dir/x.db"], "tracking.uri"),
    (["tracking.experiment=''"], "tracking.experiment"),
    (["tracking.experiment=' '"], "tracking.experiment"),
    (["resume=/nonexistent/run"], "resume"),
]


@pytest.mark.parametrize("overrides, key", PROBES, ids=[" ".join(p) for p, _ in PROBES])
def test_probe_fails_early_naming_its_key(overrides, key):
    cfg = compose_config(overrides)
    with pytest.raises(ConfigError) as info:
        validate(cfg, check_services=True)
    assert f"invalid config: {key}:" in str(info.value)


# (bad enum values: tests/config/test_config.py::test_bad_choices_fail_at_composition_naming_the_key;
# the algo node is typed at validation: test_algorithm_settings_are_typed_by_the_algorithms_schema)
@pytest.mark.parametrize("override", ["tracking.heatmap_every=-1", "domain.teleop.max_time=1",
                                      "eval.unknown_key=1"])
def test_unknown_or_removed_keys_fail_at_composition(override):
    with pytest.raises(ConfigCompositionException):
        compose_config([override])


def test_the_repairs_wall_clock_limit_key_is_gone():
    """``domain.repair.time_limit_s`` (the reference's 2 s of wall time) became
    ``safety_time_limit_s`` next to ``node_limit`` (docs/deviations.md §15): an old override
    fails at composition instead of silently meaning something else."""
    with pytest.raises(ConfigCompositionException):
        compose_config(["domain=collab1", "domain.repair.time_limit_s=2"])


SEARCHPATH_HINT = (" (your own {g} configs, e.g. conf/{g}/{n}.yaml outside the package, "
                   "need hydra.searchpath=[file://$PWD/conf]: docs/extending.md §4)")


@pytest.mark.parametrize("argv, line", [
    (["algo=nosuch"], "invalid config: algo: no choice 'nosuch'; choices: cma_mae, dsas, "
                      "map_elites, random, sas" + SEARCHPATH_HINT.format(g="algo", n="nosuch")),
    (["domain=social"], "invalid config: domain: no choice 'social'; choices: collab1, "
                        "collab1_human, collab2, teleop, teleop_blend"
                        + SEARCHPATH_HINT.format(g="domain", n="social")),
    (["algo=algo_schema"], "invalid config: algo: no choice 'algo_schema'; choices: cma_mae, "
                           "dsas, map_elites, random, sas"
                           + SEARCHPATH_HINT.format(g="algo", n="algo_schema")),
    (["surrogate.unknown_key=1"], "invalid config: surrogate.unknown_key: Key 'unknown_key' "
                                  "not in 'SurrogateConfig'"),
    (["seed=abc"], "invalid config: seed: Value 'abc' of type 'str' could not be converted to "
                   "Integer"),
    (["device=tpu"], "invalid config: device: Invalid value 'tpu', expected one of "
                     "[auto, cpu, cuda]"),
])
def test_composition_errors_are_one_line_naming_the_key(argv, line):
    """What Hydra cannot compose (an unknown key or choice, a wrong type, a bad enum value) is
    the same one line as a bad value: ``python -m sasgen`` exits 2 with it."""
    from sasgen.__main__ import composition_message

    with pytest.raises(Exception) as info:  # noqa: B017 - Hydra's own exception types
        compose_config(argv)
    assert composition_message(info.value) == line


def test_scheduler_file_of_an_unreachable_cluster(tmp_path):
    sf = tmp_path / "s.json"
    sf.write_text(json.dumps({"address": "tcp://127.0.0.1:1"}))
    cfg = compose_config(["eval=dask", f"eval.scheduler_file={sf}"])
    with pytest.raises(ConfigError, match="eval.scheduler_file: cannot reach"):
        validate(cfg, check_services=True)
    sf.write_text("{}")
    with pytest.raises(ConfigError, match="not a Dask scheduler file"):
        validate(cfg, check_services=True)


def test_cli_prints_one_line_exits_2_and_creates_no_run(tmp_path):
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    MlflowClient(tracking_uri=uri).search_experiments()  # an existing, empty store
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run(
        [sys.executable, "-m", "sasgen", "algo=dsas", "algo.lr=-1", f"tracking.uri={uri}",
         f"hydra.run.dir={tmp_path / 'run'}"],
        cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 2
    assert "invalid config: algo.lr:" in proc.stderr
    assert "Traceback" not in proc.stderr
    # A bad choice (an enum) already fails when Hydra composes, naming the key and the choices.
    bad = subprocess.run(
        [sys.executable, "-m", "sasgen", "algo=dsas", "algo.grad_opt=foo", f"tracking.uri={uri}",
         f"hydra.run.dir={tmp_path / 'run'}"],
        cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines() == [
        "sasgen: error: invalid config: algo.grad_opt: Invalid value 'foo', expected one of "
        "[gradient_ascent, adam]"]
    client = MlflowClient(tracking_uri=uri)
    assert all(not client.search_runs([e.experiment_id]) for e in client.search_experiments())
    assert not (tmp_path / "run").exists()  # a rejected config leaves no run folder
    # Nor under the default outputs/<date>/<time>: the dated folders go too, outputs/ stays.
    (tmp_path / "outputs" / "keep").mkdir(parents=True)
    bad = subprocess.run(
        [sys.executable, "-m", "sasgen", "algo=dsas", "algo.lr=-1", "tracking.enabled=false"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert bad.returncode == 2 and "invalid config: algo.lr:" in bad.stderr
    assert sorted(p.name for p in (tmp_path / "outputs").iterdir()) == ["keep"]
    # In a fresh folder the outputs/ Hydra made goes too: the folder is left as it was.
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    bad = subprocess.run(
        [sys.executable, "-m", "sasgen", "algo=dsas", "algo.lr=-1", "tracking.enabled=false"],
        cwd=fresh, capture_output=True, text=True, timeout=300, env=env)
    assert bad.returncode == 2 and "invalid config: algo.lr:" in bad.stderr
    assert list(fresh.iterdir()) == []


@pytest.mark.parametrize("argv, line", [
    (["hydra.run.dir=/proc/x"], "sasgen: error: invalid config: hydra.run.dir: cannot create "
                                "the run folder /proc/x"),
    (["algo=algo_schema"], "sasgen: error: invalid config: algo: no choice 'algo_schema'; "
                           "choices: cma_mae, dsas, map_elites, random, sas"),
    (["domain.max_time=abc"], "sasgen: error: invalid config: domain.max_time: Value 'abc' of "
                              "type 'str' could not be converted to Float"),
])
def test_cli_bad_run_folder_and_choices_are_one_line(tmp_path, argv, line):
    """Hydra's own failures (a run folder it cannot make, a schema offered as a choice) and a
    domain setting of the wrong type end like a bad value: one line, exit 2, no traceback."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run([sys.executable, "-m", "sasgen", *argv, "tracking.enabled=false"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(line), proc.stderr
