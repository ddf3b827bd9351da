"""The evaluator interface."""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any

import numpy as np

from sasgen.domains.base import ScenarioResult

__all__ = ["Evaluator"]


class Evaluator(abc.ABC):
    """Evaluates batches of raw solutions; every failure comes back as a failed result.

    While a batch runs, an evaluator calls :attr:`progress` (when set) with the number of
    scenarios just finished, as each chunk of the batch completes (the run's progress bar).
    """

    #: Called with the number of scenarios just finished (possibly from another thread).
    progress: Callable[[int], None] | None = None

    def _report(self, n: int) -> None:
        if self.progress is not None and n > 0:
            self.progress(n)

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
