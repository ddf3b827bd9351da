"""Model-free QD baselines: random search, MAP-Elites and CMA-MAE (`docs/algorithms.md` §3.4–§3.6).

Each outer iteration is one ``scheduler.ask()`` -> real evaluation -> ``scheduler.tell()``;
the scheduler and emitters persist for the whole run. The last batch is truncated so that
exactly ``budget`` scenarios are evaluated; the skipped rest is told as failed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from ribs.emitters import GaussianEmitter
from ribs.schedulers import Scheduler

from sasgen.algorithms.base import SearchAlgorithm
from sasgen.config import AlgoKind, choice
from sasgen.domains.base import Domain
from sasgen.eval.base import Evaluator
from sasgen.qd.archives import archive_metrics, make_scheduler_archive
from sasgen.qd.emitters import RestartSafeEvolutionStrategyEmitter, UniformRandomEmitter

__all__ = ["ModelFreeSearch", "build_emitters"]


def build_emitters(
    kind: AlgoKind, archive, *, domain: Domain, algo_cfg: Any, seeds: np.ndarray, me_cfg: Any
) -> list:
    """Emitters of a model-free algorithm, with every pyribs setting passed explicitly."""
    if kind is AlgoKind.random:
        return [
            UniformRandomEmitter(archive, sampler=domain.sample_uniform,
                                 batch_size=algo_cfg.batch_size, seed=int(seeds[0]))
        ]
    if kind is AlgoKind.map_elites:
        sigma = np.asarray(me_cfg.sigma, dtype=np.float64)
        return [
            GaussianEmitter(
                archive,
                sigma=float(sigma[0]) if sigma.size == 1 else sigma,
                x0=np.asarray(me_cfg.x0, dtype=np.float64),
                bounds=None,
                batch_size=int(me_cfg.batch_size),
                seed=int(seeds[0]),
            )
        ]
    if kind is AlgoKind.cma_mae:
        return [
            RestartSafeEvolutionStrategyEmitter(
                archive,
                x0=domain.x0,
                sigma0=domain.sigma0,
                ranker=choice(algo_cfg.ranker),
                es="cma_es",
                selection_rule=choice(algo_cfg.selection_rule),
                restart_rule=choice(algo_cfg.restart_rule),
                bounds=None,
                batch_size=int(algo_cfg.batch_size),
                seed=int(s),
            )
            for s in seeds
        ]
    raise ValueError(f"{kind} is not a model-free algorithm")


class ModelFreeSearch(SearchAlgorithm):
    """Random search, MAP-Elites or CMA-MAE on the real simulator.

    The scheduler owns the search archive (learning rate 0.1, threshold_min 0; 5-D with the
    region measures for collaboration) and receives the regularized objective; the final
    archive gets the raw objective (`docs/algorithms.md` §6.1).
    """

    def __init__(self, *, domain: Domain, algo_cfg: Any, me_cfg: Any, budget: int, seed: int):
        super().__init__(domain=domain, algo_cfg=algo_cfg, budget=budget, seed=seed)
        self.kind = AlgoKind(algo_cfg.kind)
        self.search_archive = make_scheduler_archive(
            domain.search_archive, solution_dim=domain.solution_dim,
            seed=int(self.rng.integers(2**31)),
        )
        n = int(algo_cfg.num_emitters) if self.kind is AlgoKind.cma_mae else 1
        seeds = self.rng.integers(0, 2**31 - 1, size=n)
        emitters = build_emitters(self.kind, self.search_archive, domain=domain,
                                  algo_cfg=algo_cfg, seeds=seeds, me_cfg=me_cfg)
        self.scheduler = Scheduler(self.search_archive, emitters, add_mode="batch")

    def attach(self, domain: Domain, *, device: str = "auto") -> None:
        super().attach(domain, device=device)
        for em in self.scheduler.emitters:
            if isinstance(em, UniformRandomEmitter):
                em._sampler = domain.sample_uniform

    def step(self, evaluator: Evaluator) -> dict[str, float]:
        solutions = self.scheduler.ask()
        n = min(len(solutions), self.remaining)
        results = self.evaluate(evaluator, solutions[:n])
        objective, measures = self.search_tell_arrays(results, len(solutions))
        self.scheduler.tell(objective, measures)
        metrics = self.batch_metrics(results)
        metrics.update(
            archive_metrics(self.search_archive, prefix="search_archive",
                            objective_range=self.domain.objective_range)
        )
        return metrics
