"""The paper's experiment configs compose, sweep what the paper ran, and their scripts parse."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from report_support import CONF_DIR

from sasgen.assembly import validate

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "experiments"

#: experiment config -> (MLflow experiment, algos, domains, seeds, extra sweep params)
PAPER = {
    "main_baselines": ("paper-main", "cma_mae,map_elites,random", "teleop,collab1,collab2",
                       "range(1,11)", {}),
    "main_surrogate": ("paper-main", "dsas,sas", "teleop,collab1,collab2", "range(1,6)", {}),
    "blend_baselines": ("paper-blend", "cma_mae,map_elites,random", "teleop_blend",
                        "range(1,11)", {}),
    "blend_surrogate": ("paper-blend", "dsas,sas", "teleop_blend", "range(1,6)", {}),
    "human_baselines": ("paper-human-search", "cma_mae,map_elites,random", "collab1_human",
                        "range(1,11)", {}),
    "human_surrogate": ("paper-human-search", "dsas,sas", "collab1_human", "range(1,6)", {}),
    "ablation_reg": ("paper-ablation-reg", "cma_mae,map_elites", "collab1", "range(1,11)",
                     {"domain.reg_coeff": "0.0,1.0"}),
    "high_team": ("paper-high-team", "sas", "collab1", "range(1,6)", {}),
}


def _compose(overrides):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=True)


def test_every_experiment_config_is_covered():
    # every paper study is covered; cpu_preset and fast are speed presets, not studies
    # (tests/config/test_config.py composes fast)
    found = {p.stem for p in (ROOT / "sasgen" / "conf" / "experiment").glob("*.yaml")}
    assert found - {"cpu_preset", "fast"} == set(PAPER)


@pytest.mark.parametrize("name", sorted(PAPER))
def test_experiment_composes_with_the_paper_sweep(name):
    mlflow_exp, algos, domains, seeds, extra = PAPER[name]
    cfg = _compose([f"experiment={name}"])
    params = OmegaConf.to_container(cfg.hydra.sweeper.params)
    assert params == {"algo": algos, "domain": domains, "seed": seeds, **extra}
    own = OmegaConf.load(ROOT / "sasgen" / "conf" / "experiment" / f"{name}.yaml")
    assert own.tracking.experiment == mlflow_exp
    # Every job of the sweep composes and validates.
    for algo in algos.split(","):
        for domain in domains.split(","):
            job = _compose([f"experiment={name}", f"algo={algo}", f"domain={domain}", "seed=1",
                            *[f"{k}={v.split(',')[0]}" for k, v in extra.items()]])
            validate(job)
            assert job.algo.name == algo and job.domain.name == domain


def test_experiment_specific_settings():
    assert _compose(["experiment=ablation_reg"]).domain.reg_coeff == 0.0
    team = _compose(["experiment=high_team"])
    assert (team.algo.name, team.domain.name) == ("sas", "collab1")
    assert str(team.domain.objective) in ("team_performance",
                                                 "CollabObjective.team_performance")
    assert _compose(["experiment=blend_baselines"]).domain.method == "blend"
    assert _compose(["experiment=human_surrogate"]).domain.human_search


def test_experiment_sets_tracking_experiment():
    cfg = _compose(["experiment=main_baselines"])
    assert cfg.tracking.experiment == "paper-main"


@pytest.mark.parametrize("preset", ["cpu_preset", "fast"])
def test_the_speed_presets_keep_the_runs_experiment(preset):
    """A speed preset changes how a run searches, not where it is logged: its runs go to the
    same MLflow experiment as the run's without it, or to the one the command line names, so
    one ``experiment=`` reads both in the report (issue 29)."""
    plain = _compose(["algo=dsas", "domain=teleop"]).tracking.experiment
    assert _compose([f"experiment={preset}", "algo=dsas", "domain=teleop"]
                    ).tracking.experiment == plain
    assert _compose([f"experiment={preset}", "algo=dsas", "domain=teleop",
                     "tracking.experiment=mine"]).tracking.experiment == "mine"


def test_cli_cfg_job_composes():
    env = dict(os.environ, HYDRA_FULL_ERROR="1")
    res = subprocess.run([sys.executable, "-m", "sasgen", "experiment=high_team", "--cfg", "job"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    job = OmegaConf.create(res.stdout)
    assert job.algo.name == "sas" and job.domain.objective == "team_performance"


@pytest.mark.parametrize("script", sorted(p.name for p in EXPERIMENTS.glob("*.sh")))
def test_scripts_parse(script):
    res = subprocess.run(["bash", "-n", str(EXPERIMENTS / script)], capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stderr


def test_smoke_rejects_unknown_study():
    res = subprocess.run(["bash", str(EXPERIMENTS / "smoke.sh"), "nope"], capture_output=True,
                         text=True, timeout=30)
    assert res.returncode == 2 and "unknown study" in res.stderr


SMOKE_STUDIES = ("main", "blend", "human_search", "ablation_reg", "high_team")


def _smoke_sweeps(study: str) -> list[list[str]]:
    """The overrides of every ``python -m sasgen -m`` line of a study script in smoke mode."""
    env = dict(os.environ, SMOKE="1", DRY_RUN="1")
    res = subprocess.run(["bash", str(EXPERIMENTS / f"{study}.sh")], env=env, cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    sweeps = []
    for line in res.stdout.splitlines():
        words = line.split()
        if words[:5] == ["+", "python", "-m", "sasgen", "-m"]:
            sweeps.append([w for w in words[5:] if not w.startswith("hydra.")])
    return sweeps


@pytest.mark.parametrize("study", SMOKE_STUDIES)
def test_every_smoke_job_validates(study):
    """A job of each algorithm of each smoke sweep (the script's overrides, the config's sweep
    params) composes and validates: the smoke overrides suit every algorithm they reach."""
    sweeps = _smoke_sweeps(study)
    assert sweeps and (ROOT / "experiments" / "smoke.sh").read_text().count(study) >= 1
    for overrides in sweeps:
        cli = dict(o.split("=", 1) for o in overrides)
        params = OmegaConf.to_container(_compose([f"experiment={cli['experiment']}"])
                                        .hydra.sweeper.params)
        params.update({k: v for k, v in cli.items() if k in params})
        fixed = [f"{k}={v}" for k, v in cli.items() if k not in params]
        # every algorithm of the sweep (the smoke keys depend on it), other params' first value
        grid = [[f"{k}={v}" for v in str(vals).split(",")[: None if k == "algo" else 1]]
                for k, vals in params.items() if k != "seed"]
        for job in itertools.product(*grid):
            cfg = _compose([*fixed, *job, "seed=1"])
            validate(cfg)
            assert cfg.budget == 60


@pytest.mark.slow
def test_smoke_ablation_end_to_end(tmp_path):
    """The G.3 smoke study: 4 tiny sweeps' worth of runs, then the grouped report."""
    env = dict(os.environ, URI=f"sqlite:///{tmp_path}/mlflow.db", REPORT_DIR=str(tmp_path / "r"),
               SWEEP_ROOT=str(tmp_path / "m"), SMOKE_SEEDS="1,2", SMOKE_BUDGET="20",
               MLFLOW_SQLALCHEMYSTORE_POOLCLASS="NullPool")
    res = subprocess.run(["bash", str(EXPERIMENTS / "smoke.sh"), "ablation_reg"], cwd=tmp_path,
                         env=env, capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    import pandas as pd

    table = pd.read_csv(tmp_path / "r" / "paper-ablation-reg-smoke" / "qd_table.csv")
    assert sorted(table["label"]) == ["cma_mae (reg_coeff=0.0)", "cma_mae (reg_coeff=1.0)",
                                      "map_elites (reg_coeff=0.0)", "map_elites (reg_coeff=1.0)"]
    assert (table["n"] == 2).all()
    sig = pd.read_csv(tmp_path / "r" / "paper-ablation-reg-smoke" / "significance.csv")
    assert len(sig) == 6


def test_a_timed_run_fixes_its_thread_count(tmp_path):
    """timed_one passes threads= itself: a timed run's evaluation processes do not depend on
    what else is busy when it starts (the threads rule's load count)."""
    stub = tmp_path / "py"
    stub.write_text("#!/usr/bin/env bash\necho \"ARGS $*\"\n")
    stub.chmod(0o755)
    script = f'source "{EXPERIMENTS}/_lib.sh"; timed_one "{tmp_path}/out" k1 algo=random'
    cpus = len(os.sched_getaffinity(0))
    for env_extra, want in (({"OMP_NUM_THREADS": "1"}, f"threads={cpus}"),
                            ({"TIMED_THREADS": "3"}, "threads=3")):
        env = dict(os.environ, PYTHON=str(stub), URI="sqlite:///x.db", **env_extra)
        res = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True,
                             timeout=30)
        assert res.returncode == 0, res.stderr
        args = next(line for line in res.stdout.splitlines() if line.startswith("ARGS"))
        assert want in args.split() and "algo=random" in args.split()
