"""Evaluation on this machine: in child processes (default) or in this process.

With ``isolation="process"`` the chunks of a batch (``chunk_size`` scenarios each) run in
``workers`` child processes (a :class:`concurrent.futures.ProcessPoolExecutor` started with
``spawn``; a run gives it the job's thread share, so a job alone uses the whole machine), which
keep their domain (PyBullet client, URDF) between batches. A scenario that kills its simulator
process (a segfault in PyBullet, an out-of-memory kill) therefore cannot kill the run: the pool
breaks, a fresh one is started, and the scenarios of every chunk that did not finish are re-run
one by one, so that only the scenario that kills its process again is reported failed; the
others keep their true results. Results depend only on the solution and its seed, so neither
the number of workers nor a re-run changes anything (tested: the same archive).

``isolation="none"`` evaluates in this process (no start-up cost, and in-process patching
works, e.g. for debugging); a segfault then ends the run, as in any Python program.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from sasgen.config import EvalConfig, Isolation
from sasgen.domains.base import Domain, ScenarioResult
from sasgen.eval.base import Evaluator
from sasgen.eval.worker import adopt_domain, evaluate_chunk

__all__ = ["Isolation", "LocalEvaluator", "domain_cfg_dict"]

log = logging.getLogger(__name__)


def domain_cfg_dict(domain_cfg: Any) -> dict:
    """A plain, resolved dict of a domain config (picklable, hashable as JSON)."""
    if isinstance(domain_cfg, DictConfig):
        return OmegaConf.to_container(domain_cfg, resolve=True, enum_to_str=True)
    return dict(domain_cfg)


def _exit_with_parent(parent: int) -> None:
    """Ends this child when the run's process is gone (even killed by SIGKILL, which leaves
    it no chance to shut its pool down): a child is never left behind, orphaned."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)


def _child_init(initializer: Callable[[], None] | None) -> None:
    # Ctrl-C reaches the whole process group: only the parent handles it, so that an
    # interrupt is never mistaken for a crashed scenario.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True,
                     name="sasgen-exit-with-parent").start()
    if initializer is not None:
        initializer()


class LocalEvaluator(Evaluator):
    """Evaluates scenarios on this machine: in ``workers`` child processes, or in this one.

    Args:
        domain_cfg: The domain config.
        timeout_s: Per-scenario wall-clock limit (SIGALRM in the evaluating process; 0
            disables it).
        timeout_retry_factor: A scenario past ``timeout_s`` runs once more under this many
            times the limit before it counts as a timeout (0: no retry).
        isolation: ``"process"`` (default) or ``"none"``; see the module docstring.
        initializer: Called once in every child process before its first scenario (e.g. to
            register a patched or custom domain); only with ``isolation="process"``.
        chunk_size: Scenarios per chunk (progress is reported per chunk; a crash re-runs only
            the unfinished chunks one by one).
        workers: Child processes evaluating chunks side by side (``isolation="process"``);
            a run passes its job's thread share (``eval.n_workers`` overrides it).
        domain: The domain already built from ``domain_cfg`` in this process (the run's):
            ``isolation="none"`` evaluates with it instead of building another.
    """

    def __init__(
        self,
        *,
        domain_cfg: Any,
        timeout_s: float = EvalConfig.timeout_s,
        timeout_retry_factor: float = EvalConfig.timeout_retry_factor,
        isolation: Isolation | str = EvalConfig.isolation,
        initializer: Callable[[], None] | None = None,
        chunk_size: int = EvalConfig.chunk_size,
        workers: int = 1,
        domain: Domain | None = None,
    ) -> None:
        if int(chunk_size) < 1:
            raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
        if int(workers) < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self._chunk = int(chunk_size)
        self._workers = int(workers)
        self._domain_cfg = domain_cfg_dict(domain_cfg)
        self._timeout_s = float(timeout_s)
        self._retry = float(timeout_retry_factor)
        if not self._retry >= 0:
            raise ValueError(f"timeout_retry_factor must be >= 0, got {timeout_retry_factor}")
        try:
            self._isolation = Isolation(getattr(isolation, "value", isolation))
        except ValueError:
            raise ValueError(
                f"eval.isolation must be one of {[i.value for i in Isolation]}, got {isolation!r}"
            ) from None
        if initializer is not None and self._isolation is not Isolation.process:
            raise ValueError("initializer= needs isolation='process'")
        self._initializer = initializer
        if domain is not None and self._isolation is Isolation.none:
            adopt_domain(self._domain_cfg, domain)  # the run's own: no second build
        self._pool: ProcessPoolExecutor | None = None
        #: Evaluation processes that died during a scenario (each one's scenario failed).
        self.crashes = 0

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self._workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_child_init,
                initargs=(self._initializer,),
            )
        return self._pool

    def _discard_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def _submit(self, solutions: np.ndarray, seeds: np.ndarray, record: bool) -> Future:
        return self._executor().submit(
            evaluate_chunk, self._domain_cfg, solutions, seeds, record, self._timeout_s,
            self._retry
        )

    def _in_child(self, solutions: np.ndarray, seeds: np.ndarray, record: bool):
        return self._submit(solutions, seeds, record).result()

    def evaluate(
        self, solutions: np.ndarray, seeds: np.ndarray, *, record: bool = False
    ) -> list[ScenarioResult]:
        solutions, seeds = np.asarray(solutions), np.asarray(seeds)
        starts = range(0, len(solutions), self._chunk)
        chunks = [(solutions[i : i + self._chunk], seeds[i : i + self._chunk]) for i in starts]
        if self._isolation is Isolation.none:
            parts = []
            for sols, sds in chunks:
                parts.append(evaluate_chunk(self._domain_cfg, sols, sds, record,
                                            self._timeout_s, self._retry))
                self._report(len(sols))
            return [r for part in parts for r in part]
        futures = {self._submit(sols, sds, record): k for k, (sols, sds) in enumerate(chunks)}
        parts: list[list[ScenarioResult] | None] = [None] * len(chunks)
        broken = False
        for future in as_completed(futures):
            k = futures[future]
            try:
                parts[k] = future.result()
            except BrokenProcessPool:
                broken = True
                continue
            self._report(len(parts[k]))
        if broken:
            self._discard_pool()
            for k, (sols, sds) in enumerate(chunks):
                if parts[k] is None:
                    parts[k] = self._one_by_one(sols, sds, record)
                    self._report(len(sols))
        return [r for part in parts for r in part]

    def _one_by_one(self, solutions: np.ndarray, seeds: np.ndarray,
                    record: bool) -> list[ScenarioResult]:
        """A chunk whose process died, re-run one scenario at a time in a fresh process."""
        log.warning(
            "an evaluation process died during a chunk of %d scenarios; re-running them one "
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


#: Deprecated: the former name of :class:`LocalEvaluator` (``eval=local``; it runs a pool of
#: child processes, not a serial loop), kept for outside code that imports it.
SerialEvaluator = LocalEvaluator
