"""The time left of a SAS / DSAS run: the cost model, the phases an outer iteration reports, and
that neither the phase hook nor the measured costs are search state."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch
from support import compose_config

from sasgen.algorithms.projection import inner_iterations_of_run, outer_loop_seconds
from sasgen.domains import build_domain
from sasgen.eval import build_evaluator
from sasgen.run import build_algorithm


def test_outer_loop_seconds_sums_the_phases_of_the_iterations_left():
    # 250 evaluations left at 100 picks: iterations of 100, 100 and 50 picks, the retrain
    # growing with the dataset (1 ms per sample): (0.1 + 5 + 10) + (0.2 + 5 + 10) + (0.3 + 5 + 5).
    kw = dict(left_evals=250, dataset_size=100, picks=100, inner_itrs=50, eval_s=0.1,
              inner_s=0.1, train_s=lambda n: n / 1000)
    assert outer_loop_seconds(**kw) == pytest.approx(40.6)
    # In the current iteration's training, 2 s of it left: its inner loop and picks follow
    # before the iterations left (the picks of 100 count against the 250 left).
    mid_train = outer_loop_seconds(**kw, phase="train", phase_left_s=2.0)
    assert mid_train == pytest.approx(2.0 + 5 + 10 + (0.2 + 5 + 10) + (0.3 + 5 + 5))
    mid_inner = outer_loop_seconds(**kw, phase="inner", phase_left_s=1.0)
    assert mid_inner == pytest.approx(1.0 + 10 + (0.2 + 5 + 10) + (0.3 + 5 + 5))
    # An evaluate phase: the caller's left_evals already excludes its batch.
    assert outer_loop_seconds(**kw, phase="evaluate", phase_left_s=3.0) == pytest.approx(43.6)
    assert outer_loop_seconds(**{**kw, "left_evals": 0}) == 0.0
    with pytest.raises(ValueError, match="picks"):
        outer_loop_seconds(**{**kw, "picks": 0})


def test_inner_iterations_of_run_only_for_surrogate_algorithms():
    paper = compose_config(["algo=dsas", "domain=teleop"])
    assert inner_iterations_of_run(paper) == 10_000 * 99  # 9,900 evaluations at 100 blocks
    preset = compose_config(["algo=dsas", "domain=teleop", "experiment=cpu_preset"])
    assert inner_iterations_of_run(preset) == 500 * 19
    assert inner_iterations_of_run(compose_config(["algo=cma_mae"])) == 0


TINY = ["algo=dsas", "domain=teleop", "budget=30", "seed=2", "algo.initial_sols=10",
        "algo.inner_itrs=6", "algo.num_emitters=1", "algo.batch_size=4",
        "surrogate.training.epochs=2", "surrogate.training.min_steps=0", "device=cpu",
        "eval.isolation=none", "progress=false", "tracking.enabled=false"]


def test_outer_iterations_report_their_phases_and_an_eta():
    cfg = compose_config(TINY)
    algo = build_algorithm(cfg, build_domain(cfg.domain))
    seen: list[tuple[str, int, int]] = []
    etas: list[float | None] = []

    def hook(phase, done, total):
        seen.append((phase, done, total))
        etas.append(algo.eta_s(algo.evals))

    algo.phase_hook = hook
    with build_evaluator(cfg.eval, cfg.domain) as evaluator:
        algo.iterate(evaluator)  # the initial scenarios: one evaluate phase, no ETA yet
        assert seen == [("evaluate", 0, 10)] and etas == [None]
        seen.clear()
        algo.iterate(evaluator)
    phases = [p for p, _, _ in seen]
    first = {p: phases.index(p) for p in ("train", "inner", "evaluate")}
    assert first["train"] < first["inner"] < first["evaluate"]
    train = [(d, t) for p, d, t in seen if p == "train" and d > 0]
    steps = algo.model.training_rows(10) // 10  # 2 + 2 epochs of one batch
    assert [d for d, _ in train] == list(range(1, steps + 1)) and {t for _, t in train} == {steps}
    assert [d for p, d, _ in seen if p == "inner"] == list(range(7))
    # Once a retrain, an inner iteration and an evaluation are timed, the ETA is known.
    assert etas[-1] is not None and etas[-1] > 0
    assert set(algo.costs) >= {"eval_s", "train_row_s", "inner_s", "picks"}
    state = algo.state_dict()
    assert not {"phase_hook", "costs", "_phase", "_iteration_start"} & set(state)
    assert pickle.loads(pickle.dumps(algo)).phase_hook is None  # a hook holding a bar pickles


def test_the_training_step_callback_changes_no_weight():
    cfg = compose_config(TINY)
    domain = build_domain(cfg.domain)
    weights = []
    for on_step in (None, lambda done, total: None):
        algo = build_algorithm(cfg, domain)
        with build_evaluator(cfg.eval, cfg.domain) as evaluator:
            algo.iterate(evaluator)
        algo.model.train(algo.dataset, on_step=on_step)
        weights.append({k: v.clone() for k, v in algo.model.pred_net.state_dict().items()})
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert np.isfinite(float(next(iter(weights[0].values())).float().sum()))
