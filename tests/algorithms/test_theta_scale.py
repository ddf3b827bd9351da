"""The CMA-ES based algorithms search in the coordinates of ``domain.theta_scale`` and store θ
in the domain's units (sasgen/domains/scale.py, docs/extending.md §3), on a small domain whose
entries span 0-60 m, 0-1 and 0-5 s (``tests/scaled_domain.py``)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import scaled_domain
from omegaconf import OmegaConf, open_dict
from scaled_domain import domain_config
from support import compose_config, interrupted_run

from sasgen.algorithms.model_free import CMAMAE
from sasgen.algorithms.surrogate_assisted import DSAS
from sasgen.domains import build_domain
from sasgen.run import run
from sasgen.tracking import MemorySink

RANGE = {"theta_scale": "range", "sigma0": 0.1}
SCALE = np.array([60.0, 1.0, 5.0])
TINY = ["progress=false", "tracking.enabled=false", "device=cpu", "eval.isolation=none",
        "algo.batch_size=10", "algo.num_emitters=2"]
SURROGATE = ["surrogate=mlp", "algo.inner_itrs=4", "algo.initial_sols=20",
             "surrogate.training.epochs=2"]


def _cfg(algo: str, settings: dict, overrides=()):
    tiny = TINY + (SURROGATE if algo in ("sas", "dsas") else [])
    cfg = compose_config([f"algo={algo}", *tiny, *overrides])
    with open_dict(cfg):
        cfg.domain = OmegaConf.create(domain_config(**settings))
    return cfg


def _run(tmp_path, algo, settings, *, budget=50, seed=2, name="run"):
    cfg = _cfg(algo, settings, [f"budget={budget}", f"seed={seed}"])
    return run(cfg, output_dir=tmp_path / name, extra_sinks=[MemorySink()])


def _sorted(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.sort_values("index").reset_index(drop=True)


@pytest.mark.parametrize("settings, spread", [({"sigma0": 0.1}, 0.1 * np.ones(3)),
                                              (RANGE, 0.1 * SCALE)])
def test_cma_samples_have_the_per_entry_spread(settings, spread):
    """The first CMA-ES batch around x0: one sigma0 for all of θ, or a share of each range."""
    domain = build_domain(domain_config(**settings))
    cfg = _cfg("cma_mae", settings)
    cfg.algo.batch_size, cfg.algo.num_emitters = 4000, 1
    algo = CMAMAE(domain=domain, algo_cfg=cfg.algo, budget=4000, seed=0)
    theta = algo.theta_scale.to_theta(algo.scheduler.ask())
    np.testing.assert_allclose(theta.std(axis=0) / spread, 1.0, atol=0.05)
    np.testing.assert_allclose(theta.mean(axis=0), domain.x0, atol=4 * spread.max() / 60)


def test_dsas_scores_theta_and_steps_on_gradients_in_search_coordinates(monkeypatch):
    domain = build_domain(domain_config(**RANGE))
    cfg = _cfg("dsas", RANGE)
    algo = DSAS(domain=domain, algo_cfg=cfg.algo, surrogate_cfg=cfg.surrogate, budget=100,
                seed=0, device="cpu")
    w = np.array([[0.02, 1.0, 0.1], [1 / 60, 0.0, 0.0], [0.0, 0.5, 0.1]])  # linear in θ
    seen, told = [], []

    class Linear:
        def score_with_jacobian(self, theta):
            seen.append(theta)
            out = theta @ w.T
            return out[:, 0], out[:, 1:], np.broadcast_to(w, (len(theta), 3, 3)).copy(), \
                np.ones(len(theta), bool)

        def score(self, theta):
            seen.append(theta)
            out = theta @ w.T
            return out[:, 0], out[:, 1:], np.ones(len(theta), bool)

    scheduler = algo._make_scheduler()
    tell_dqd = scheduler.tell_dqd
    monkeypatch.setattr(scheduler, "tell_dqd",
                        lambda obj, meas, jac: (told.append(jac.copy()), tell_dqd(obj, meas, jac)))
    algo._inner_step(scheduler, Linear())
    # The solution point is x0 in θ (within 1 ulp), the gradients go back times the scale.
    np.testing.assert_array_almost_equal_nulp(seen[0][0], domain.x0, nulp=1)
    np.testing.assert_array_equal(told[0][0], w * SCALE)
    assert np.ptp(seen[1][:, 0]) > 1.0  # the batch moved by metres, not by shares of them


@pytest.mark.parametrize("algo", ["cma_mae", "sas", "dsas"])
def test_archives_hold_theta_in_the_domains_units(tmp_path, algo):
    result = _run(tmp_path, algo, RANGE)
    a, domain = result.algorithm, result.algorithm.domain
    assert a.evals == 50 and a.theta_scale.scale.tolist() == SCALE.tolist()
    final = a.final_archive.data()
    assert len(final["solution"]) > 3
    # Each elite replays from its stored θ and seed to its stored objective and measures.
    for sol, seed, obj, meas in zip(final["solution"], final["seed"], final["objective"],
                                    final["measures"]):
        r = domain.evaluate(sol, seed=int(seed))
        assert r.objective == obj and np.array_equal(r.measures, meas)
    sols = final["solution"]
    assert np.all(sols > domain.theta_lower - SCALE) and np.all(sols < domain.theta_upper + SCALE)
    assert np.ptp(sols[:, 0]) > 5.0  # metres, not shares of the 60 m range
    if algo == "cma_mae":  # its search archive is written in θ too
        stored = pd.read_parquet(result.output_dir / "archive" / "search_archive.parquet")
        x = a.search_archive.data(return_type="pandas")
        cols = [f"solution_{j}" for j in range(3)]
        np.testing.assert_array_equal(_sorted(stored)[cols].to_numpy(),
                                      _sorted(x)[cols].to_numpy() * SCALE)
        for row in _sorted(stored).itertuples():
            r = domain.evaluate(np.array([getattr(row, c) for c in cols]), seed=0)
            assert r.search_objective == row.objective  # the θ that was evaluated


@pytest.mark.parametrize("algo", ["cma_mae", "dsas"])
def test_same_seed_same_archive(tmp_path, algo):
    """Same seed, same archive: the map is deterministic."""
    a = _run(tmp_path, algo, RANGE, budget=40, name="a").algorithm.final_archive
    b = _run(tmp_path, algo, RANGE, budget=40, name="b").algorithm.final_archive
    pd.testing.assert_frame_equal(_sorted(a.data(return_type="pandas")),
                                  _sorted(b.data(return_type="pandas")), check_exact=True)


@pytest.mark.parametrize("algo", ["cma_mae", "dsas"])
def test_unit_ranges_search_as_theta_itself(tmp_path, monkeypatch, algo):
    """With every range 1 the scale is 1 and the search is bit for bit the unscaled one."""
    monkeypatch.setattr(scaled_domain, "BOUNDS", tuple((n, 0.0, 1.0, u)
                                                       for n, *_, u in scaled_domain.BOUNDS))
    a = _run(tmp_path, algo, {"sigma0": 0.1}, budget=40, name="none").algorithm
    b = _run(tmp_path, algo, RANGE, budget=40, name="range").algorithm
    assert a.theta_scale.is_identity and b.theta_scale.scale.tolist() == [1.0, 1.0, 1.0]
    pd.testing.assert_frame_equal(_sorted(a.final_archive.data(return_type="pandas")),
                                  _sorted(b.final_archive.data(return_type="pandas")),
                                  check_exact=True)


@pytest.mark.parametrize("algo", ["cma_mae", "dsas"])
def test_a_checkpoint_resumes_the_scaled_search(tmp_path, algo):
    """The emitters' state in search coordinates resumes under the same config."""
    from sasgen.assembly import validate

    reference = _run(tmp_path, algo, RANGE, budget=60, name="ref").algorithm
    run_dir = tmp_path / "killed"
    interrupted_run(validate(_cfg(algo, RANGE, ["budget=60", "seed=2"])).cfg, run_dir,
                    iterations=2)
    resumed = run(_cfg(algo, RANGE, ["budget=60", "seed=2", f"resume={run_dir}"]),
                  output_dir=tmp_path / "unused").algorithm
    assert resumed.itr == reference.itr > 2 and resumed.theta_scale.scale.tolist() == SCALE.tolist()
    pd.testing.assert_frame_equal(_sorted(resumed.final_archive.data(return_type="pandas")),
                                  _sorted(reference.final_archive.data(return_type="pandas")),
                                  check_exact=True)
