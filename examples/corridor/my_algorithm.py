"""A tiny QD algorithm from outside the package: a random walk from the archive's elites.

Each outer iteration draws ``batch_size`` elites of the final archive (the domain's ``x0`` while
it is empty), adds Gaussian steps of ``algo.step_size`` times each θ entry's nominal range and
evaluates them for real; the base class inserts the results in the final archive. Named in
``conf/algo/my_random_walk.yaml`` by its dotted path (``_target_: my_algorithm.RandomWalk``),
its settings typed by :class:`RandomWalkSettings`; docs/extending.md §5 walks through it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from sasgen.algorithms.base import AlgoSettings, SearchAlgorithm
from sasgen.config import finite, require


@dataclasses.dataclass
class RandomWalkSettings(AlgoSettings):
    """The walk's settings, beside those every algorithm has (``_target_``, ``name``,
    ``num_emitters``, ``batch_size``). A mistyped key or a wrong type fails when the config is
    validated, naming ``algo.<key>``."""

    step_size: float = 0.1  # Gaussian step, a fraction of each θ entry's nominal range


class RandomWalk(SearchAlgorithm):
    """Gaussian steps from uniformly drawn elites of the final archive."""

    settings_schema = RandomWalkSettings
    #: The algorithm-dependent settings it reads (logged as the run's params; others are not).
    config_keys = ("algo.batch_size", "algo.step_size", "domain.x0")
    #: How reports name it and where they list it (after the built-ins, ranked 0-4).
    label = "Random walk"
    report_rank = 5

    def __init__(self, *, domain, algo_cfg, budget: int, seed: int) -> None:
        super().__init__(domain=domain, algo_cfg=algo_cfg, budget=budget, seed=seed)
        # self.algo_cfg: algo_cfg typed by RandomWalkSettings (its defaults filled in)
        self.scale = float(self.algo_cfg.step_size) * (domain.theta_upper - domain.theta_lower)

    @classmethod
    def from_config(cls, cfg: Any, domain) -> RandomWalk:
        return cls(domain=domain, algo_cfg=cfg.algo, budget=cfg.budget, seed=cfg.seed)

    @classmethod
    def check_config(cls, cfg: Any, domain) -> None:
        step = cfg.algo.step_size
        require(finite(step) and step > 0, "algo.step_size", f"must be > 0, got {step!r}")

    def propose(self) -> np.ndarray:
        """The next solutions: parents from the archive (or x0) plus Gaussian steps."""
        n = min(int(self.algo_cfg.batch_size), self.remaining)
        elites = self.final_archive.data("solution")
        if len(elites) == 0:
            elites = self.domain.x0[None]
        parents = elites[self.rng.integers(len(elites), size=n)]
        return parents + self.rng.normal(size=parents.shape) * self.scale

    def step(self, evaluator) -> dict[str, float]:
        results = self.evaluate(evaluator, self.propose())
        return self.batch_metrics(results)

    # state_dict / load_state_dict: the base class's are enough here. They hold every
    # attribute but the domain and the config: the final archive, the generator (self.rng),
    # the counters and self.scale, so a resumed run continues the same walk.
