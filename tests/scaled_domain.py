"""A small numpy domain whose θ entries have ranges of very different sizes, for the per-entry
scales of ``domain.theta_scale`` (:mod:`sasgen.domains.scale`).

θ = [distance (0-60 m), share (0-1), delay (0-5 s)]; the objective and the two measures are
smooth functions of the clipped θ in units of each range, the clip cost is the regularization.
No occupancy grid (``surrogate=mlp``); deterministic, microseconds per scenario. Importable as
``scaled_domain`` (``tests`` is on the path), so a config names ``scaled_domain.ScaledDomain``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sasgen.domains import Domain, Measure, Objective, Parameter, ScenarioResult

BOUNDS = (("distance", 0.0, 60.0, "m"), ("share", 0.0, 1.0, ""), ("delay", 0.0, 5.0, "s"))


class ScaledDomain(Domain):
    """Measures: the distance's share of its range and the mean of the other two shares."""

    measures = (Measure("distance_share"), Measure("mean_share"))
    search_measure_names = ("distance_share", "mean_share")

    def __init__(self, *, cfg: Any) -> None:
        self._init_common(cfg)
        self.theta = tuple(Parameter(n, lo, hi, u) for n, lo, hi, u in BOUNDS)
        self.objective = Objective(name="score", unit="", range=(0.0, 2.5))
        self.lower, self.upper = self.theta_lower, self.theta_upper

    def simulate(self, solution: np.ndarray, *, seed: int, record: bool = False) -> ScenarioResult:
        del seed, record
        raw = np.asarray(solution, dtype=np.float64)
        t = np.clip(raw, self.lower, self.upper)
        reg = float(np.sum(np.maximum(0.0, np.maximum(self.lower - raw, raw - self.upper)) ** 2))
        u = (t - self.lower) / (self.upper - self.lower)
        objective = float(1.0 + np.sin(3.0 * u[0]) * u[1] + 0.5 * u[2])
        measures = np.array([u[0], 0.5 * (u[1] + u[2])])
        return ScenarioResult(ok=True, objective=objective,
                              search_objective=objective - self.reg_coeff * reg,
                              measures=measures, search_measures=measures.copy(), reg_cost=reg,
                              scenario=t)

    def surrogate_regularization(self, solutions):
        import torch

        lower = torch.as_tensor(self.lower, dtype=solutions.dtype)
        upper = torch.as_tensor(self.upper, dtype=solutions.dtype)
        viol = torch.clamp(lower - solutions, min=0.0) + torch.clamp(solutions - upper, min=0.0)
        return (viol**2).sum(dim=1)


def domain_config(**settings: Any) -> dict:
    """The ``domain`` config node: a 10 x 10 final archive, 2 x 2 downsample blocks, the rest
    derived, and ``settings`` (e.g. ``theta_scale="range"``) on top."""
    return {"_target_": f"{__name__}.ScaledDomain", "name": "scaled",
            "final_archive": {"dims": [10, 10], "ranges": [[0.0, 1.0], [0.0, 1.0]]},
            "downsample_dims": [2, 2], **settings}
