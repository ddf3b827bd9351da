"""Small numpy domains with one and three measures, for the surrogate over any measure count.

Plugins of the `docs/extending.md` contract (a :class:`~sasgen.domains.Domain` subclass, no
settings of their own): θ is a point of ``[0, 1]^4``; the episode is a straight walk from
``(θ0, θ1)`` to ``(θ2, θ3)`` whose cells make the one occupancy grid; the objective and the
measures are smooth functions of the clipped θ. Deterministic and microseconds per scenario.
The module is importable as ``measure_domains`` (``tests/surrogates/conftest.py``), so a
config names the classes as ``measure_domains.ThreeMeasureDomain`` / ``...OneMeasureDomain``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sasgen.domains import Domain, Measure, Objective, Parameter, ScenarioResult
from sasgen.domains.occupancy import occupancy_grid

DIM = 4


class _WalkDomain(Domain):
    """θ = [start x, start y, goal x, goal y] in the unit square; clip penalty as reg."""

    measures: tuple[Measure, ...] = ()

    def __init__(self, *, cfg: Any) -> None:
        self._init_common(cfg)
        self.theta = tuple(Parameter(n, 0.0, 1.0) for n in ("sx", "sy", "gx", "gy"))
        self.search_measure_names = self.measure_names
        self.objective = Objective(name="walk score", unit="", range=(0.0, 2.0))
        self.lower, self.upper = self.theta_lower, self.theta_upper

    occupancy_names = ("walker",)

    def _measures(self, t: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def simulate(self, solution: np.ndarray, *, seed: int, record: bool = False) -> ScenarioResult:
        del seed, record
        raw = np.asarray(solution, dtype=np.float64)
        t = np.clip(raw, self.lower, self.upper)
        reg = float(np.sum(np.maximum(0.0, np.maximum(self.lower - raw, raw - self.upper)) ** 2))
        objective = float(1.0 + np.sin(3.0 * t[0]) * t[1] + 0.5 * t[2] * t[3])
        measures = self._measures(t)
        path = np.linspace(t[:2], t[2:], 16)
        grid = occupancy_grid(path, (0.0, 0.0), (1.0, 1.0))[None]
        return ScenarioResult(ok=True, objective=objective,
                              search_objective=objective - self.reg_coeff * reg,
                              measures=measures, search_measures=measures.copy(), reg_cost=reg,
                              occupancy=grid, scenario=t)

    def surrogate_regularization(self, solutions):
        import torch

        lower = torch.as_tensor(self.lower, dtype=solutions.dtype)
        upper = torch.as_tensor(self.upper, dtype=solutions.dtype)
        viol = torch.clamp(lower - solutions, min=0.0) + torch.clamp(solutions - upper, min=0.0)
        return (viol**2).sum(dim=1)


class ThreeMeasureDomain(_WalkDomain):
    """Measures: walk length / √2, mean x, mean y (each in [0, 1])."""

    measures = (Measure("length"), Measure("mean_x"), Measure("mean_y"))

    def _measures(self, t: np.ndarray) -> np.ndarray:
        length = float(np.hypot(t[2] - t[0], t[3] - t[1])) / np.sqrt(2.0)
        return np.array([length, 0.5 * (t[0] + t[2]), 0.5 * (t[1] + t[3])])


class OneMeasureDomain(_WalkDomain):
    """Measure: walk length / √2 (in [0, 1])."""

    measures = (Measure("length"),)

    def _measures(self, t: np.ndarray) -> np.ndarray:
        return np.array([float(np.hypot(t[2] - t[0], t[3] - t[1])) / np.sqrt(2.0)])


def domain_config(cls: type[_WalkDomain], *, cells: int = 10, blocks: int = 2) -> dict:
    """The ``domain`` config node of one of these domains: ``cells`` per measure in the final
    archive, ``blocks`` per measure in the downsample archive; the rest derived."""
    m = len(cls.measures)
    return {"_target_": f"{__name__}.{cls.__name__}", "name": cls.__name__.lower(),
            "final_archive": {"dims": [cells] * m, "ranges": [[0.0, 1.0]] * m},
            "downsample_dims": [blocks] * m}


def build(cls: type[_WalkDomain], **kwargs: Any) -> _WalkDomain:
    """The domain, built from :func:`domain_config` as a run builds it."""
    from sasgen.domains import build_domain

    return build_domain(domain_config(cls, **kwargs))
