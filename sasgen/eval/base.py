"""The evaluator interface."""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any

import numpy as np

from sasgen.domains.base import ScenarioResult

__all__ = ["ChunkedProgress", "Evaluator", "with_progress"]


class Evaluator(abc.ABC):
    """Evaluates batches of raw solutions; every failure comes back as a failed result.

    An evaluator whose :attr:`reports_progress` is true calls :attr:`progress` with the number
    of scenarios just finished while a batch runs (Dask: as each chunk completes);
    :func:`with_progress` gives the others the same by splitting batches.
    """

    #: Whether :meth:`evaluate` calls :attr:`progress` itself as scenarios finish.
    reports_progress = False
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


class ChunkedProgress(Evaluator):
    """Wraps an evaluator that reports no progress: evaluates batches in chunks and reports
    each. Results are those of the wrapped evaluator (a result depends only on its solution and
    seed, never on the batch split).

    Args:
        inner: The evaluator (closed with this one).
        progress: Called with the size of every finished chunk.
        chunk: Scenarios per chunk.
    """

    def __init__(self, *, inner: Evaluator, progress: Callable[[int], None], chunk: int) -> None:
        if int(chunk) < 1:
            raise ValueError(f"chunk must be >= 1, got {chunk}")
        self.inner = inner
        self.progress = progress
        self._chunk = int(chunk)

    def evaluate(
        self, solutions: np.ndarray, seeds: np.ndarray, *, record: bool = False
    ) -> list[ScenarioResult]:
        results: list[ScenarioResult] = []
        for i in range(0, len(solutions), self._chunk):
            part = self.inner.evaluate(solutions[i : i + self._chunk], seeds[i : i + self._chunk],
                                       record=record)
            results.extend(part)
            self._report(len(part))
        return results

    def close(self) -> None:
        self.inner.close()

    def __getattr__(self, name: str) -> Any:
        # Anything else (n_workers, warm_up, ...) is the wrapped evaluator's.
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)


def with_progress(evaluator: Evaluator, progress: Callable[[int], None] | None, *,
                  chunk: int = 16) -> Evaluator:
    """``evaluator`` reporting finished scenarios to ``progress`` while batches run.

    Args:
        evaluator: Any evaluator.
        progress: The callback; ``None`` returns ``evaluator`` unchanged.
        chunk: Chunk size for evaluators that do not report progress themselves.
    """
    if progress is None:
        return evaluator
    if evaluator.reports_progress:
        evaluator.progress = progress
        return evaluator
    return ChunkedProgress(inner=evaluator, progress=progress, chunk=chunk)
