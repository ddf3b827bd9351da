"""Model-free QD baselines: random search, MAP-Elites and CMA-MAE (`docs/algorithms.md` §3.4–§3.6).

Each outer iteration is one ``scheduler.ask()`` -> real evaluation -> ``scheduler.tell()``;
the scheduler and emitters persist for the whole run. The last batch is truncated so that
exactly ``budget`` scenarios are evaluated; the skipped rest is told as failed.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from ribs.emitters import GaussianEmitter
from ribs.schedulers import Scheduler

from sasgen.algorithms.base import AlgoSettings, SearchAlgorithm
from sasgen.config.schemas import Ranker, RestartRule, SelectionRule
from sasgen.domains.base import Domain
from sasgen.eval.base import Evaluator
from sasgen.qd.archives import archive_metrics, make_scheduler_archive
from sasgen.qd.emitters import UniformRandomEmitter, cma_emitters

__all__ = ["CMAMAE", "EvolutionStrategySettings", "MapElites", "ModelFreeSearch", "RandomSearch"]

#: Settings of the CMA-ES based emitters (CMA-MAE, SAS, DSAS).
ES_KEYS = ("algo.num_emitters", "algo.batch_size", "algo.ranker", "algo.selection_rule",
           "algo.restart_rule", "domain.x0", "domain.sigma0", "domain.theta_scale")


@dataclasses.dataclass
class EvolutionStrategySettings(AlgoSettings):
    """Settings of the CMA-ES based emitters (CMA-MAE; SAS and DSAS add theirs): every pyribs
    setting explicit (`docs/algorithms.md` §3, `docs/libraries.md` §3)."""

    ranker: Ranker = Ranker["imp"]
    selection_rule: SelectionRule = SelectionRule.mu
    restart_rule: RestartRule = RestartRule.basic


class ModelFreeSearch(SearchAlgorithm):
    """A model-free QD search on the real simulator: one scheduler for the whole run.

    The scheduler owns the search archive (learning rate 0.1, threshold_min 0; 5-D with the
    region measures for collaboration) and receives the regularized objective; the final
    archive gets the raw objective (`docs/algorithms.md` §6.1). Subclasses give the emitters.
    """

    def __init__(self, *, domain: Domain, algo_cfg: Any, budget: int, seed: int,
                 me_cfg: Any = None) -> None:
        super().__init__(domain=domain, algo_cfg=algo_cfg, budget=budget, seed=seed)
        self.search_archive = make_scheduler_archive(
            domain.search_archive, solution_dim=domain.solution_dim,
            seed=int(self.rng.integers(2**31)),
        )
        seeds = self.rng.integers(0, 2**31 - 1, size=self.num_emitters(self.algo_cfg))
        emitters = self.emitters(self.search_archive, seeds=seeds, me_cfg=me_cfg)
        self.scheduler = Scheduler(self.search_archive, emitters, add_mode="batch")

    @classmethod
    def from_config(cls, cfg: Any, domain: Domain) -> ModelFreeSearch:
        return cls(domain=domain, algo_cfg=cfg.algo, me_cfg=cfg.domain.map_elites,
                   budget=cfg.budget, seed=cfg.seed)

    @classmethod
    def num_emitters(cls, algo_cfg: Any) -> int:
        """How many emitters (seeds) the scheduler has; one unless the algorithm says."""
        return 1

    def emitters(self, archive, *, seeds: np.ndarray, me_cfg: Any) -> list:
        """The scheduler's emitters on ``archive``, one per seed."""
        raise NotImplementedError

    def step(self, evaluator: Evaluator) -> dict[str, float]:
        solutions = self.scheduler.ask()
        n = min(len(solutions), self.remaining)
        results = self.evaluate(evaluator, self.theta_scale.to_theta(solutions[:n]))
        objective, measures = self.search_tell_arrays(results, len(solutions))
        self.scheduler.tell(objective, measures)
        metrics = self.batch_metrics(results)
        metrics.update(
            archive_metrics(self.search_archive, prefix="search_archive",
                            objective_range=self.domain.objective_range)
        )
        return metrics


class RandomSearch(ModelFreeSearch):
    """Random search: uniform samples of the nominal scenario space (`docs/algorithms.md` §3.6)."""

    config_keys = ("algo.batch_size",)
    label = "Random Search"
    report_rank = 4

    def emitters(self, archive, *, seeds: np.ndarray, me_cfg: Any) -> list:
        return [UniformRandomEmitter(archive, sampler=self.domain.sample_uniform,
                                     batch_size=self.algo_cfg.batch_size, seed=int(seeds[0]))]

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        for em in self.scheduler.emitters:  # the sampler is the (new) domain's
            em._sampler = self.domain.sample_uniform


class MapElites(ModelFreeSearch):
    """MAP-Elites: one Gaussian emitter with the domain's sigma, x0 and batch size
    (``domain.map_elites``, `docs/algorithms.md` §3.5)."""

    config_keys = ("domain.map_elites",)
    label = "MAP-Elites"
    report_rank = 3

    def emitters(self, archive, *, seeds: np.ndarray, me_cfg: Any) -> list:
        sigma = np.asarray(me_cfg.sigma, dtype=np.float64)
        return [GaussianEmitter(archive, sigma=float(sigma[0]) if sigma.size == 1 else sigma,
                                x0=np.asarray(me_cfg.x0, dtype=np.float64), bounds=None,
                                batch_size=int(me_cfg.batch_size), seed=int(seeds[0]))]


class CMAMAE(ModelFreeSearch):
    """CMA-MAE: ``algo.num_emitters`` CMA-ES emitters on the soft search archive
    (`docs/algorithms.md` §3.4)."""

    settings_schema = EvolutionStrategySettings
    config_keys = ES_KEYS
    label = "CMA-MAE"
    report_rank = 2
    scaled_search = True

    @classmethod
    def num_emitters(cls, algo_cfg: Any) -> int:
        return int(algo_cfg.num_emitters)

    def emitters(self, archive, *, seeds: np.ndarray, me_cfg: Any) -> list:
        return cma_emitters(archive, algo_cfg=self.algo_cfg,
                            x0=self.theta_scale.to_search(self.domain.x0),
                            sigma0=self.domain.sigma0, seeds=seeds)
