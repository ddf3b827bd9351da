"""``python -m sasgen`` on a terminal: help, config errors and a quiet run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Third-party lines that used to reach the terminal in every run.
NOISE = ("pybullet build time", "argv[0]=", "INFO mlflow", "alembic", "Creating initial MLflow",
         "Traceback", "Warning")


def _sasgen(args: list[str], cwd: Path, *, python_flags: tuple[str, ...] = (),
            timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.run([sys.executable, *python_flags, "-m", "sasgen", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=timeout)


def test_help_lists_real_choices_and_examples(tmp_path):
    proc = _sasgen(["--help"], tmp_path, timeout=60)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert text.startswith("usage: python -m sasgen")
    assert "powered by Hydra" not in text and "_schema" not in text
    assert "cma_mae, dsas, map_elites, random, sas" in text
    assert "collab1, collab1_human, collab2, teleop, teleop_blend" in text
    assert "mlp, occupancy" in text and "dask, local" in text and "experiment=fast" in text
    examples = text.split("examples:")[1].split("after a run:")[0].splitlines()
    assert sum(line.strip().startswith("python -m sasgen") for line in examples) == 4
    assert "hydra.searchpath=[file://DIR/conf]" in text  # bringing a domain of your own
    assert examples[1].strip().startswith("python -m sasgen experiment=fast algo=dsas")
    for command in ("python -m sasgen.report", "python -m sasgen.inspect.explore run_id=<id>",
                    "python -m sasgen.inspect.replay run_id=<id>"):
        assert f"  {command}" in text
    assert not list(tmp_path.iterdir())  # help writes nothing


def test_bad_value_fails_fast_with_one_line(tmp_path):
    # -X importtime lists every module imported: the check runs before the heavy ones.
    proc = _sasgen(["budget=-5"], tmp_path, python_flags=("-X", "importtime"), timeout=120)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if not line.startswith("import time:")]
    assert lines == ["sasgen: error: invalid config: budget: must be > 0, got -5"]
    imported = {line.split("|")[-1].strip() for line in proc.stderr.splitlines()
                if line.startswith("import time:")}
    assert not imported & {"ribs", "torch", "pybullet", "mlflow", "sasgen.run"}
    assert not (tmp_path / "mlflow.db").exists()  # no MLflow store, no run
    assert not list(tmp_path.glob("outputs/*/*/metrics.jsonl"))


def test_a_run_prints_no_third_party_noise(tmp_path):
    from mlflow.tracking import MlflowClient

    proc = _sasgen(["algo=random", "budget=20", "algo.batch_size=10", "seed=1"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for text in (proc.stdout, proc.stderr):
        assert not [n for n in NOISE if n in text], text
    done = proc.stdout[proc.stdout.index("done: 20 evaluations"):]
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    (r,) = client.search_runs([client.get_experiment_by_name("sasgen").experiment_id])
    eid, rid = r.info.experiment_id, r.info.run_id
    assert f"MLflow run {rid} in experiment 'sasgen' (id {eid})" in done
    assert f"mlflow ui --backend-store-uri sqlite:///{tmp_path}/mlflow.db" in done
    assert f"http://127.0.0.1:5000/#/experiments/{eid}/runs/{rid}?workflowType=machine_learning" in done
    assert r.data.tags["mlflow.source.name"].endswith("__main__.py")
    assert not [k for k in r.data.params if k.startswith("surrogate")]
    hist = client.get_metric_history(rid, "evals/total")
    assert sorted((m.step, m.value) for m in hist) == [(0, 0.0), (10, 10.0), (20, 20.0)]


def test_paper_scale_on_a_cpu_says_so_projects_its_hours_and_names_the_preset(tmp_path):
    """DSAS with the paper's settings on a CPU: one note before the run with the preset
    command, then the hours projected from its first retrain and inner iterations; Ctrl-C
    then ends it with one line (the full interrupt and resume path: tests/test_resume.py)."""
    import re
    import signal
    import time

    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    env.pop("MLFLOW_TRACKING_URI", None)
    args = ["algo=dsas", "domain=teleop", "device=cpu", "algo.initial_sols=20", "seed=1"]
    proc = subprocess.Popen([sys.executable, "-m", "sasgen", *args], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    deadline = time.time() + 600
    while time.time() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if "projected: about" in line:
            break
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=120)
    text = "".join(lines) + rest
    assert proc.returncode == 130, text[-3000:]
    (note,) = [x for x in lines if x.startswith("sasgen: note:")]
    assert "10,000 inner iterations per outer iteration (about 1,000,000 in all)" in note
    assert note.rstrip().endswith("In minutes: python -m sasgen experiment=fast "
                                  "algo=dsas domain=teleop device=cpu algo.initial_sols=20 seed=1")
    (projected,) = [x for x in lines if "projected: about" in x]
    hours = float(re.search(r"projected: about ([\d.]+) h for 10,000 evaluations", projected)[1])
    assert hours > 1 and "experiment=fast runs in minutes" in projected
    assert "Traceback" not in text
    assert [x for x in text.splitlines() if x.startswith("sasgen: SIGINT: stopped after outer "
                                                         "iteration 1 (20/10000 evaluations")]


@pytest.mark.parametrize("preset", ["cpu_preset", "fast"])
def test_the_presets_print_no_paper_scale_note(tmp_path, preset):
    """At their own inner-loop length (no algo.inner_itrs override): below the paper's scale."""
    proc = _sasgen([f"experiment={preset}", "algo=sas", "domain=teleop", "budget=24",
                    "algo.initial_sols=20", "surrogate.training.min_steps=0",
                    "surrogate.training.epochs=1", "surrogate.training.steps=5",
                    "algo.inner_patience=2", "tracking.enabled=false"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "note:" not in proc.stderr + proc.stdout and "projected" not in proc.stdout
