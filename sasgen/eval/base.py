"""The evaluator interface."""

from __future__ import annotations

import abc
from typing import Any

import numpy as np

from sasgen.domains.base import ScenarioResult

__all__ = ["Evaluator", "build_evaluator"]


class Evaluator(abc.ABC):
    """Evaluates batches of raw solutions; every failure comes back as a failed result."""

    @abc.abstractmethod
    def evaluate(
        self, solutions: np.ndarray, seeds: np.ndarray, *, record: bool = False
    ) -> list[ScenarioResult]:
        """Evaluates ``solutions`` ``(n, solution_dim)`` with one seed each ``(n,)``.

        Results are returned in input order. The result of a solution depends only on the
        solution and its seed, never on how the batch is split across workers.
        """

    def close(self) -> None:
        """Releases resources (clusters, clients)."""

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def build_evaluator(eval_cfg: Any, domain_cfg: Any) -> Evaluator:
    """Builds the evaluator named by ``eval_cfg.kind`` (``local`` or ``dask``)."""
    kind = str(eval_cfg.kind)  # an EvalKind, checked when the config is composed
    if kind == "local":
        from sasgen.eval.local import SerialEvaluator

        return SerialEvaluator(
            domain_cfg=domain_cfg,
            timeout_s=float(eval_cfg.timeout_s),
            isolation=eval_cfg.isolation,
        )
    if kind == "dask":
        from sasgen.eval.dask import DaskEvaluator

        return DaskEvaluator(
            domain_cfg=domain_cfg,
            address=eval_cfg.address,
            scheduler_file=eval_cfg.scheduler_file,
            n_workers=eval_cfg.n_workers,
            chunk_size=int(eval_cfg.chunk_size),
            timeout_s=float(eval_cfg.timeout_s),
            dashboard=bool(eval_cfg.dashboard),
            host=str(eval_cfg.host),
        )
    raise ValueError(f"eval.kind must be one of ['local', 'dask'], got {kind!r}")
