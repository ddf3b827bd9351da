"""Evaluation on Dask distributed (`ecosystem.md` §6).

With no address a ``LocalCluster`` is started (one single-threaded worker process per core, no
dashboard unless asked); with ``address`` (``tcp://host:port``) or ``scheduler_file`` the
evaluator joins an existing cluster (e.g. ``dask-scheduler`` + ``dask-worker --nthreads 1`` on
SLURM nodes). Solutions are sent in chunks of ``chunk_size`` to keep the ~2 ms per-task
overhead small; each solution carries its own seed, so results do not depend on the number of
workers. The evaluation function lives in :mod:`sasgen.eval.worker`, which caches the domain
(and its PyBullet world) per worker process.

Faults: a worker that dies has its tasks re-run elsewhere by Dask (``allowed-failures``); a
chunk still running after its time limit (``timeout_s`` per scenario times the chunk length)
becomes failed results with reason ``timeout`` and the worker holding it is restarted.
"""

from __future__ import annotations

import logging
import os
from typing import Any

import numpy as np

from sasgen.domains.base import ScenarioResult
from sasgen.eval.base import Evaluator
from sasgen.eval.local import domain_cfg_dict
from sasgen.eval.worker import evaluate_chunk

__all__ = ["DaskEvaluator"]

log = logging.getLogger("sasgen")


# Without a dashboard nobody reads the workers' statistical profiler (it samples the task
# thread's stack every 10 ms, taking the GIL from the evaluation) or the 0.5 s system monitor.
# Switching them off raised the 2-core teleop speed-up from a median 1.64x to 1.75x per round
# (benchmarks/dask_scaling.py). Nannies pass this config on to their worker processes.
_QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
}


def _worker_setup() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


class DaskEvaluator(Evaluator):
    """Farms evaluations out to Dask workers.

    Args:
        domain_cfg: The domain config.
        address: Scheduler address of an existing cluster (None: start a LocalCluster).
        scheduler_file: Scheduler file of an existing cluster.
        n_workers: LocalCluster workers (None: number of cores).
        chunk_size: Solutions per task.
        timeout_s: Per-scenario wall-clock limit (0 disables it).
        dashboard: Start the LocalCluster dashboard on :8787 (needs bokeh).
    """

    def __init__(
        self,
        *,
        domain_cfg: Any,
        address: str | None = None,
        scheduler_file: str | None = None,
        n_workers: int | None = None,
        chunk_size: int = 4,
        timeout_s: float = 60.0,
        dashboard: bool = False,
    ) -> None:
        from distributed import Client, LocalCluster

        self._domain_cfg = domain_cfg_dict(domain_cfg)
        self._chunk = max(1, int(chunk_size))
        self._timeout_s = float(timeout_s)
        self._cluster = None
        if address or scheduler_file:
            self.client = Client(address=address, scheduler_file=scheduler_file)
        else:
            import dask

            with dask.config.set(_QUIET if not dashboard else {}):
                self._cluster = LocalCluster(
                    n_workers=int(n_workers or os.cpu_count() or 1),
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":8787" if dashboard else None,
                )
            self.client = Client(self._cluster)
        self.client.register_worker_callbacks(_worker_setup)

    def warm_up(self, solutions: np.ndarray, seeds: np.ndarray) -> int:
        """Evaluates ``solutions`` once on EVERY worker, so that each builds its domain.

        A fresh worker pays the domain's start-up (imports, PyBullet world, URDF) on its first
        task; a benchmark that warms up through ``evaluate`` reaches only the worker that got
        the task. Results are discarded. Returns the number of workers warmed up.
        """
        solutions = np.asarray(solutions, dtype=np.float64)
        out = self.client.run(evaluate_chunk, self._domain_cfg, solutions, np.asarray(seeds),
                              False, 0.0)
        return len(out)

    @property
    def n_workers(self) -> int:
        return len(self.client.scheduler_info()["workers"])

    def evaluate(
        self, solutions: np.ndarray, seeds: np.ndarray, *, record: bool = False
    ) -> list[ScenarioResult]:
        from distributed import wait

        solutions = np.asarray(solutions, dtype=np.float64)
        seeds = np.asarray(seeds)
        bounds = list(range(0, len(solutions), self._chunk))
        futures = [
            self.client.submit(evaluate_chunk, self._domain_cfg, solutions[i : i + self._chunk],
                               seeds[i : i + self._chunk], record, 0.0, pure=False)
            for i in bounds
        ]
        limit = None
        if self._timeout_s > 0:
            # Chunks queue behind each other; allow every chunk its own limit.
            per_worker = -(-len(futures) // max(1, self.n_workers))
            limit = 1.5 * self._timeout_s * self._chunk * per_worker + 2.0
        try:
            wait(futures, timeout=limit)
        except TimeoutError:
            pass  # the futures still pending are handled below
        not_done = {f for f in futures if not f.done()}
        results: list[ScenarioResult] = []
        stuck_workers: set[str] = set()
        for i, fut in zip(bounds, futures):
            chunk = solutions[i : i + self._chunk]
            if fut in not_done:
                processing = self.client.processing()
                stuck_workers.update(w for w, keys in processing.items() if fut.key in keys)
                fut.cancel()
                results.extend(ScenarioResult.failure(
                    f"timeout: chunk ran past {limit:.0f} s", scenario=s) for s in chunk)
                continue
            try:
                results.extend(fut.result())
            except Exception as exc:  # noqa: BLE001 - e.g. a worker killed too often
                results.extend(ScenarioResult.failure(f"worker error: {exc!r}", scenario=s)
                               for s in chunk)
        if stuck_workers:
            log.warning("restarting hung Dask workers %s", sorted(stuck_workers))
            try:
                self.client.restart_workers(sorted(stuck_workers))
            except Exception as exc:  # noqa: BLE001
                log.error("could not restart workers: %s", exc)
        return results

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
