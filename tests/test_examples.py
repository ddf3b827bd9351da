"""The corridor example (``examples/corridor``, `docs/extending.md` §2-§5): a domain and an
algorithm from outside the package.

The unit tests build the domain in this process; the end-to-end tests copy the example to a
folder outside the repository and run it as a user would, with nothing but ``PYTHONPATH`` and
``hydra.searchpath`` pointing at the copy: the five algorithms and the example's own one
(tiny budgets, one sqlite store), then the report and the scenario explorer on those runs.
"""

from __future__ import annotations

import ast
import json
import math
import os
import pickle
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "corridor"
DOMAIN_FILE = EXAMPLE / "corridor_domain.py"
YAML = EXAMPLE / "conf" / "domain" / "corridor.yaml"

#: What the domain module may import: the public API of sasgen, numpy and the standard library
#: at module level; torch and matplotlib only lazily, inside the hook that needs them.
ALLOWED_SASGEN = {"sasgen.domains", "sasgen.domains.base", "sasgen.domains.occupancy",
                  "sasgen.config"}
LAZY = {"torch": "surrogate_regularization", "matplotlib": "draw_topdown"}


# ---------------------------------------------------------------------- the domain, in process


@pytest.fixture
def corridor(monkeypatch):
    """A builder of the corridor domain from its YAML, with ``key=value`` overrides."""
    from sasgen.domains import build_domain

    monkeypatch.syspath_prepend(str(EXAMPLE))

    def build(**overrides):
        cfg = OmegaConf.load(YAML)
        for key, value in overrides.items():
            if value is None:
                cfg.pop(key)
            else:
                OmegaConf.update(cfg, key, value)
        return build_domain(cfg)

    return build


def _run(domain, theta, **kwargs):
    return domain.evaluate(np.asarray(theta, dtype=np.float64), seed=0, **kwargs)


def test_known_scenarios(corridor):
    d = corridor()
    free_time = (d.goal[0] - d.start[0]) / d.robot_speed  # 9 m at 1 m/s
    # A human standing in the far corner, out of the way: the robot drives almost straight.
    r = _run(d, [9.5, 0.25, 9.5, 0.25, 1.0, 0.5, 0.0])
    assert r.ok and r.info["reached"] and not r.info["contact"]
    assert free_time <= r.objective <= free_time + 0.3
    assert d.outcome(r).text == f"robot reached the end at {r.objective:.2f} s"
    # A human standing in the middle of the corridor leaves no room to pass: time-out.
    r = _run(d, [5.0, 1.0, 5.0, 1.0, 1.0, 0.5, 0.0])
    assert r.ok and not r.info["reached"] and r.info["blocked"]
    assert r.objective == d.max_time
    assert d.outcome(r).status == "timed_out"
    assert d.outcome(r).text == "timed out at 20 s: blocked by the human"
    assert r.measures[1] == pytest.approx(d.stop_distance, abs=0.01)  # it stopped in time
    # Walking head-on and pausing in the middle for 2 s: slower than the free drive.
    r = _run(d, d.x0)
    assert r.ok and r.info["reached"] and r.objective > free_time + 0.5
    assert r.measures[0] == 180.0  # head-on


def test_a_scenario_it_cannot_simulate_is_a_scenario_error(corridor):
    """A human that starts on the robot: ScenarioError, a failed result with its reason
    (docs/extending.md §2.3, §4.5); the YAML's ranges never reach it, wider ones do."""
    d = corridor(human_x=[0.0, 9.5])
    r = _run(d, [0.6, 1.1, 5.0, 1.0, 1.0, 0.5, 0.0])
    assert not r.ok and r.reason == "scenario error: the human starts on the robot"
    assert d.outcome(r).status == "failed"
    assert _run(d, [1.2, 1.0, 5.0, 1.0, 1.0, 0.5, 0.0]).ok  # clear of the robot


def test_results_are_complete_and_deterministic(corridor):
    d = corridor()
    thetas = d.sample_uniform(np.random.default_rng(1), 50)
    for theta in thetas:
        r = d.evaluate(theta, seed=3)
        assert r.ok, r.reason
        assert np.all(np.isfinite(r.measures)) and r.measures.shape == (2,)
        assert np.array_equal(r.search_measures, r.measures)
        assert 0.0 <= r.measures[0] <= 180.0 and r.measures[1] >= 0.0
        assert 0.0 < r.objective <= d.max_time
        assert r.reg_cost == 0.0 and r.search_objective == r.objective
        assert r.occupancy.shape == (1, 32, 32) and r.occupancy.sum() == pytest.approx(1.0)
        again = d.evaluate(theta, seed=4, record=True)  # another seed, recording: same numbers
        assert (again.objective, again.search_objective) == (r.objective, r.search_objective)
        assert np.array_equal(again.measures, r.measures)
        assert np.array_equal(again.occupancy, r.occupancy)
        traj = again.trajectories
        assert traj["robot"].shape == traj["human"].shape == (len(traj["t"]), 2)


def test_clip_cost_outside_the_bounds(corridor):
    import torch

    d = corridor()
    theta = d.x0.copy()
    theta[1] = -1.0  # start y 1.25 m below its bound
    theta[4] = 3.0  # speed 1.5 m/s above
    r = _run(d, theta)
    assert r.ok
    assert r.reg_cost == pytest.approx(1.25**2 + 1.5**2)
    assert r.search_objective == pytest.approx(r.objective - d.reg_coeff * r.reg_cost)
    assert np.array_equal(r.scenario, np.clip(theta, d.theta_lower, d.theta_upper))
    clipped = _run(d, r.scenario)
    assert clipped.objective == r.objective and clipped.reg_cost == 0.0
    batch = torch.tensor(np.stack([theta, d.x0]), requires_grad=True)
    reg = d.surrogate_regularization(batch)
    assert reg.shape == (2,)
    assert reg.detach().numpy() == pytest.approx([r.reg_cost, 0.0])
    reg.sum().backward()
    assert batch.grad[0, 1] < 0 and batch.grad[0, 4] > 0  # differentiable, pointing outwards


def test_settings_are_checked(corridor):
    from sasgen.config import ConfigError

    with pytest.raises(ConfigError, match=r"^invalid config: domain\.max_time: must be > 0"):
        corridor(max_time=0.0)
    with pytest.raises(ConfigError, match=r"^invalid config: domain\.stop_distance: "):
        corridor(stop_distance=2.0)
    with pytest.raises(ConfigError, match=r"^invalid config: domain\.dt: missing value"):
        corridor(dt=None)
    with pytest.raises(ConfigError, match=r"^invalid config: domain\.margin: "):
        corridor(margin="wide")


def test_draw_topdown_writes_a_png(corridor, tmp_path):
    d = corridor()
    r = _run(d, d.x0, record=True)
    assert d.has_hook("draw_topdown") and not d.has_hook("animate")
    png = d.draw_topdown(r.trajectories, tmp_path / "topdown.png", title="x0",
                         outcome=d.outcome(r).text)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_throughput(corridor):
    """At least 300 scenarios per second on one core (best of three batches of 100)."""
    d = corridor()
    thetas = d.sample_uniform(np.random.default_rng(2), 100)
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        for theta in thetas:
            d.evaluate(theta, seed=0)
        best = min(best, time.perf_counter() - start)
    assert len(thetas) / best >= 300


def test_no_occupancy_means_mlp_only(corridor):
    """A domain without occupancy grids: ``surrogate=occupancy`` is refused, ``mlp`` accepted."""
    from sasgen.algorithms.registry import algorithm_class
    from sasgen.config import ConfigError

    d = corridor()
    d.occupancy_names = ()
    target = "sasgen.algorithms.surrogate_assisted.SAS"
    sas = algorithm_class(target)
    cfg = OmegaConf.create({"algo": {"_target_": target, "name": "sas", "inner_itrs": 10,
                                     "initial_sols": 10},
                            "surrogate": {"model": "occupancy"}, "device": "cpu"})
    with pytest.raises(ConfigError, match="records no occupancy grids.*use surrogate=mlp"):
        sas.check_config(cfg, d)
    cfg.surrogate.model = "mlp"
    sas.check_config(cfg, d)


class _InProcess:
    """The smallest evaluator: one scenario after another, in this process."""

    def __init__(self, domain):
        self.domain = domain

    def evaluate(self, solutions, seeds, *, record=False):
        return [self.domain.evaluate(x, seed=int(k), record=record) for x, k in zip(solutions, seeds)]


def test_random_walk_checks_its_settings_and_resumes_exactly(corridor):
    """The example algorithm (`docs/extending.md` §5): its check and its state contract."""
    from my_algorithm import RandomWalk

    from sasgen.config import ConfigError

    d = corridor()
    algo = {"_target_": "my_algorithm.RandomWalk", "name": "my_random_walk", "batch_size": 6}
    cfg = OmegaConf.create({"algo": RandomWalk.settings(algo), "budget": 40, "seed": 7})
    assert cfg.algo.step_size == 0.1  # its schema's default
    RandomWalk.check_config(cfg, d)
    bad = OmegaConf.merge(cfg, {"algo": {"step_size": 0}})
    with pytest.raises(ConfigError, match=r"^invalid config: algo\.step_size: must be > 0"):
        RandomWalk.check_config(bad, d)
    # Its schema types the settings: a wrong type or an unknown key is named.
    with pytest.raises(ConfigError, match=r"^invalid config: algo\.step_size: "):
        RandomWalk.settings({**algo, "step_size": "big"})
    with pytest.raises(ConfigError, match=r"^invalid config: algo\.stepsize: "):
        RandomWalk.settings({**algo, "stepsize": 0.2})
    evaluator = _InProcess(d)
    whole = RandomWalk.from_config(cfg, d)
    while not whole.done:
        whole.iterate(evaluator)
    first = RandomWalk.from_config(cfg, d)
    for _ in range(3):
        first.iterate(evaluator)
    resumed = RandomWalk.from_config(cfg, d)
    resumed.load_state_dict(pickle.loads(pickle.dumps(first.state_dict())))
    while not resumed.done:
        resumed.iterate(evaluator)
    assert resumed.evals == whole.evals == 40 and resumed.itr == whole.itr == 7
    for archive in (whole.final_archive, resumed.final_archive):
        assert len(archive) > 1
    a, b = (alg.final_archive.data(["index", "objective", "solution"]) for alg in (whole, resumed))
    order_a, order_b = np.argsort(a["index"]), np.argsort(b["index"])
    for field in ("index", "objective", "solution"):
        assert np.array_equal(a[field][order_a], b[field][order_b])


def test_module_is_small_and_imports_only_the_public_api():
    text = DOMAIN_FILE.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    tree = ast.parse(text)
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}

    def function_of(node):
        while node in parents:
            node = parents[node]
            if isinstance(node, ast.FunctionDef):
                return node.name
        return None

    seen = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "relative import"
            names = [node.module]
        else:
            continue
        for name in names:
            root = name.split(".")[0]
            seen.add(name)
            if root in LAZY:
                assert function_of(node) == LAZY[root], f"{name} imported outside {LAZY[root]}"
            elif root == "sasgen":
                assert name in ALLOWED_SASGEN, f"{name} is not public API"
            else:
                assert root == "numpy" or root in sys.stdlib_module_names, name
    assert {"numpy", "sasgen.domains", "sasgen.domains.occupancy", "torch"} <= seen


# ---------------------------------------------------------------------- end to end, outside

#: The runs, as two sweeps (one process each, so the imports are paid twice, not six times):
#: the model-free algorithms and the example's own, then SAS and DSAS with the CPU preset, a few
#: inner iterations and one training epoch (into the same experiment as the others).
SWEEPS = [
    (("random", "map_elites", "cma_mae", "my_random_walk"),
     ["budget=40", "algo.batch_size=10", "algo.num_emitters=2"]),
    (("sas", "dsas"),
     ["experiment=cpu_preset", "tracking.experiment=sasgen", "budget=44", "algo.initial_sols=40",
      "algo.inner_itrs=3", "algo.num_emitters=2", "algo.batch_size=10",
      "surrogate.training.epochs=1", "surrogate.training.min_steps=0"]),
]
ALGOS = [algo for algos, _ in SWEEPS for algo in algos]


def _python(args: list[str], *, cwd: Path, example: Path, timeout: float = 300):
    env = dict(os.environ, PYTHONPATH=str(example), OMP_NUM_THREADS="1")
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def outside(tmp_path_factory):
    """The example copied outside the repository, with the runs of :data:`SWEEPS` done there."""
    work = tmp_path_factory.mktemp("corridor_outside")
    assert ROOT not in work.parents
    example = work / "corridor"
    shutil.copytree(EXAMPLE, example, ignore=shutil.ignore_patterns("__pycache__"))
    uri = f"sqlite:///{work}/mlflow.db"
    procs = [_python(["-m", "sasgen", "-m", f"hydra.searchpath=[file://{example}/conf]",
                      "domain=corridor", f"algo={','.join(algos)}", f"tracking.uri={uri}",
                      *overrides], cwd=work, example=example) for algos, overrides in SWEEPS]
    return {"work": work, "example": example, "uri": uri, "procs": procs}


def _runs(uri: str) -> dict:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name("sasgen")
    runs = client.search_runs([exp.experiment_id])
    return {r.data.params["algo.name"]: r for r in runs if "algo.name" in r.data.params}


def test_every_algorithm_runs_from_outside(outside):
    for proc in outside["procs"]:
        assert proc.returncode == 0, proc.stderr[-3000:]
    runs = _runs(outside["uri"])
    assert sorted(runs) == sorted(ALGOS)
    for algo, run in runs.items():
        assert run.info.status == "FINISHED", algo
        assert run.data.params["domain.name"] == "corridor"
        assert run.data.metrics["archive/qd_score"] > 0, algo
    walk = runs["my_random_walk"].data.params
    assert "algo.step_size" in walk and "algo.num_emitters" not in walk  # its config_keys
    assert walk["facts.algo_label"] == "Random walk"


def test_report_on_the_runs(outside):
    out = outside["work"] / "report"
    proc = _python(["-m", "sasgen.report", "experiment=sasgen", f"tracking_uri={outside['uri']}",
                    f"out={out}"], cwd=outside["work"], example=outside["example"])
    assert proc.returncode == 0, proc.stderr[-3000:]
    table = (out / "qd_table.md").read_text(encoding="utf-8")
    assert "corridor" in table or "Robot and human in a corridor" in table
    # The example algorithm's label and rank come from its class (logged as facts.*).
    assert table.index("DSAS") < table.index("Random Search") < table.index("Random walk")


def test_explorer_on_a_run(outside):
    run = _runs(outside["uri"])["dsas"]
    out = outside["work"] / "explore"
    # The replays in this process (the runs' child processes already imported the example).
    proc = _python(["-m", "sasgen.inspect.explore", f"run_id={run.info.run_id}",
                    f"tracking_uri={outside['uri']}", "top=3", "blocks=false",
                    "eval.isolation=none", f"out={out}"],
                   cwd=outside["work"], example=outside["example"])
    assert proc.returncode == 0, proc.stderr[-3000:]  # 0: every replay was exact
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "closest_approach" in page and "data:image/png;base64," in page
    # The domain draws from above but has no animation hook: each scenario has its top-down
    # picture and no GIF, its numbers and its outcome text all the same.
    model = json.loads((out / "explorer.json").read_text())
    scenarios = list(model["scenarios"].values())
    assert scenarios and all(set(s["images"]) == {"topdown"} for s in scenarios)
    assert all(s["outcome"][0].startswith(("robot reached the end", "timed out"))
               for s in scenarios)
    assert "data:image/gif" not in page


def test_left_out_search_settings_are_derived_from_the_facts(corridor):
    """The corridor YAML gives x0, theta_scale, sigma0 and the final archive only; the rest
    follows the rules of Domain.derive_search_settings (docs/extending.md §3)."""
    d = corridor()
    span = d.theta_upper - d.theta_lower
    assert set(d.derived_settings) == {"map_elites.x0", "map_elites.sigma",
                                       "map_elites.batch_size", "search_archive",
                                       "downsample_dims", "objective_norm"}
    me = d.settings.map_elites
    assert list(me.x0) == list(d.x0) and me.batch_size == 30
    np.testing.assert_allclose(list(me.sigma), 0.1 * span)
    assert d.search_archive.dims == d.final_archive.dims == (36, 30)
    assert d.search_archive.ranges == d.final_archive.ranges
    assert (d.search_archive.learning_rate, d.search_archive.threshold_min) == (0.1, 0.0)
    assert d.downsample_dims == (7, 6) and d.objective_norm == 20.0 and d.reg_coeff == 1.0
    # A value the YAML gives wins; with x0 left out it is the box's centre, and sigma0 0.1 of
    # the narrowest range in the search coordinates: 0.1 in units of each range, 0.1 of the
    # pause point's 0-1 in θ's own (docs/extending.md §3.1).
    assert corridor(downsample_dims=[6, 5]).downsample_dims == (6, 5)
    np.testing.assert_array_equal(d.theta_scale.scale, span)
    centred = corridor(x0=None, sigma0=None)
    np.testing.assert_allclose(centred.x0, (d.theta_lower + d.theta_upper) / 2)
    assert centred.sigma0 == 0.1
    assert list(centred.settings.map_elites.x0) == list(centred.x0)
    unscaled = corridor(theta_scale=None, sigma0=None)
    assert unscaled.theta_scale.is_identity and unscaled.sigma0 == pytest.approx(0.1 * span.min())
