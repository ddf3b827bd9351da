"""Serial in-process evaluation."""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from sasgen.domains.base import ScenarioResult
from sasgen.eval.base import Evaluator
from sasgen.eval.worker import evaluate_chunk

__all__ = ["SerialEvaluator", "domain_cfg_dict"]


def domain_cfg_dict(domain_cfg: Any) -> dict:
    """A plain, resolved dict of a domain config (picklable, hashable as JSON)."""
    if isinstance(domain_cfg, DictConfig):
        return OmegaConf.to_container(domain_cfg, resolve=True, enum_to_str=True)
    return dict(domain_cfg)


class SerialEvaluator(Evaluator):
    """Evaluates scenarios one after another in this process.

    Args:
        domain_cfg: The domain config.
        timeout_s: Per-scenario wall-clock limit (SIGALRM; 0 disables it).
    """

    def __init__(self, *, domain_cfg: Any, timeout_s: float = 0.0) -> None:
        self._domain_cfg = domain_cfg_dict(domain_cfg)
        self._timeout_s = float(timeout_s)

    def evaluate(
        self, solutions: np.ndarray, seeds: np.ndarray, *, record: bool = False
    ) -> list[ScenarioResult]:
        return evaluate_chunk(self._domain_cfg, solutions, seeds, record, self._timeout_s)
