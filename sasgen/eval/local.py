"""Serial evaluation on this machine: in a child process (default) or in this process.

With ``isolation="process"`` the scenarios of a batch run one after another in a single child
process (a :class:`concurrent.futures.ProcessPoolExecutor` with one worker, started with
``spawn``), which keeps its domain (PyBullet client, URDF) between batches. A scenario that kills
the simulator process (a segfault in PyBullet, an out-of-memory kill) therefore cannot kill the
run: the pool breaks, a fresh child is started, and the scenarios of that batch are re-run one
by one, each in the fresh child, so that only the scenario that kills the child again is
reported failed; the others keep their true results. Results depend only on the solution and
its seed, so re-running them changes nothing.

``isolation="none"`` evaluates in this process (no start-up cost, and in-process patching
works, e.g. for debugging); a segfault then ends the run, as in any Python program.
"""

from __future__ import annotations

import logging
import multiprocessing
import signal
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from sasgen.config import Isolation
from sasgen.domains.base import ScenarioResult
from sasgen.eval.base import Evaluator
from sasgen.eval.worker import evaluate_chunk

__all__ = ["Isolation", "SerialEvaluator", "domain_cfg_dict"]

log = logging.getLogger(__name__)


def domain_cfg_dict(domain_cfg: Any) -> dict:
    """A plain, resolved dict of a domain config (picklable, hashable as JSON)."""
    if isinstance(domain_cfg, DictConfig):
        return OmegaConf.to_container(domain_cfg, resolve=True, enum_to_str=True)
    return dict(domain_cfg)


def _child_init(initializer: Callable[[], None] | None) -> None:
    # Ctrl-C reaches the whole process group: only the parent handles it, so that an
    # interrupt is never mistaken for a crashed scenario.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer()


class SerialEvaluator(Evaluator):
    """Evaluates scenarios one after another, in a child process or in this one.

    Args:
        domain_cfg: The domain config.
        timeout_s: Per-scenario wall-clock limit (SIGALRM in the evaluating process; 0
            disables it).
        isolation: ``"process"`` (default) or ``"none"``; see the module docstring.
        initializer: Called once in every child process before its first scenario (e.g. to
            register a patched or custom domain); only with ``isolation="process"``.
        chunk_size: Scenarios per chunk (progress is reported per chunk; a crash re-runs only
            its chunk one by one).
    """

    def __init__(
        self,
        *,
        domain_cfg: Any,
        timeout_s: float = 0.0,
        isolation: Isolation | str = Isolation.process,
        initializer: Callable[[], None] | None = None,
        chunk_size: int = 16,
    ) -> None:
        if int(chunk_size) < 1:
            raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
        self._chunk = int(chunk_size)
        self._domain_cfg = domain_cfg_dict(domain_cfg)
        self._timeout_s = float(timeout_s)
        try:
            self._isolation = Isolation(getattr(isolation, "value", isolation))
        except ValueError:
            raise ValueError(
                f"eval.isolation must be one of {[i.value for i in Isolation]}, got {isolation!r}"
            ) from None
        if initializer is not None and self._isolation is not Isolation.process:
            raise ValueError("initializer= needs isolation='process'")
        self._initializer = initializer
        self._pool: ProcessPoolExecutor | None = None
        #: Evaluation processes that died during a scenario (each one's scenario failed).
        self.crashes = 0

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=1,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_child_init,
                initargs=(self._initializer,),
            )
        return self._pool

    def _discard_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def _in_child(self, solutions: np.ndarray, seeds: np.ndarray, record: bool):
        future = self._executor().submit(
            evaluate_chunk, self._domain_cfg, solutions, seeds, record, self._timeout_s
        )
        return future.result()

    def evaluate(
        self, solutions: np.ndarray, seeds: np.ndarray, *, record: bool = False
    ) -> list[ScenarioResult]:
        solutions, seeds = np.asarray(solutions), np.asarray(seeds)
        results: list[ScenarioResult] = []
        for i in range(0, len(solutions), self._chunk):
            part = self._evaluate_chunk(solutions[i : i + self._chunk],
                                        seeds[i : i + self._chunk], record)
            results += part
            self._report(len(part))
        return results

    def _evaluate_chunk(self, solutions: np.ndarray, seeds: np.ndarray,
                        record: bool) -> list[ScenarioResult]:
        if self._isolation is Isolation.none:
            return evaluate_chunk(self._domain_cfg, solutions, seeds, record, self._timeout_s)
        try:
            return self._in_child(solutions, seeds, record)
        except BrokenProcessPool:
            self._discard_pool()
        log.warning(
            "the evaluation process died during a chunk of %d scenarios; re-running them one "
            "by one in a fresh process", len(solutions))
        results = []
        for solution, seed in zip(solutions, seeds):
            try:
                results += self._in_child(solution[None], np.asarray([seed]), record)
            except BrokenProcessPool:
                self._discard_pool()
                self.crashes += 1
                log.warning("scenario (seed %d) killed its evaluation process", int(seed))
                results.append(ScenarioResult.failure(
                    "crash: the scenario killed its evaluation process (e.g. a segfault in "
                    "the simulator)", scenario=np.asarray(solution)))
        return results

    def close(self) -> None:
        self._discard_pool()
