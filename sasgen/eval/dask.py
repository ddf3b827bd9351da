"""Evaluation on Dask distributed (`docs/libraries.md` §6).

With no address a ``LocalCluster`` is started (one single-threaded worker process per core, no
dashboard unless asked); with ``address`` (``tcp://host:port``) or ``scheduler_file`` the
evaluator joins an existing cluster (e.g. ``dask-scheduler`` + ``dask-worker --nthreads 1`` on
SLURM nodes). With ``cluster="slurm"`` the workers are SLURM jobs started by dask-jobqueue's
``SLURMCluster`` (the scheduler runs in this process, on ``host``): ``jobs`` jobs of ``cores``
single-threaded worker processes each; the evaluator waits up to ``wait_s`` for all of them.
Solutions are sent in chunks of ``chunk_size`` to keep the ~2 ms per-task
overhead small; each solution carries its own seed, so results do not depend on the number of
workers. The evaluation function lives in :mod:`sasgen.eval.worker`, which caches the domain
(and its PyBullet world) per worker process.

Faults: a worker that dies has its tasks re-run elsewhere by Dask (``allowed-failures``). A
chunk that still fails (e.g. one scenario segfaults every worker it runs on: ``KilledWorker``)
is split: its scenarios are re-run one task each, so only the faulty one becomes a failed
result. A chunk still running after its time limit (``timeout_s`` per scenario times the chunk
length) becomes failed results with reason ``timeout`` and the worker holding it is restarted.
A LocalCluster's scheduler, workers and dashboard listen on ``host`` (loopback by default).
"""

from __future__ import annotations

import functools
import logging
import os
from typing import Any

import numpy as np

from sasgen.config import EvalConfig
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
# A task that was running on 2 workers when they died is declared failed (KilledWorker) at
# once, instead of after 4 deaths (Dask's default 3 allowed failures): a scenario that crashes
# its process is found fast, and the chunks that died beside it are re-run one by one.
_LOCAL = {"distributed.scheduler.allowed-failures": 1}
#: The SLURM jobs' name (``squeue -n sasgen-dask``).
SLURM_JOB_NAME = "sasgen-dask"


def _env_exports(config: dict[str, Any]) -> list[str]:
    """Dask config as the environment variables a worker started outside this process reads
    (``DASK_`` prefix, ``__`` between levels)."""
    return [f"export DASK_{key.upper().replace('.', '__').replace('-', '_')}={value}"
            for key, value in config.items()]


def _worker_setup() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


def _slurm_cluster(*, host: str, dashboard_address: str, worker_config: dict[str, Any],
                   cores: int, memory: str, walltime: str, queue: str | None) -> Any:
    """A dask-jobqueue ``SLURMCluster`` with no jobs yet: each job runs ``cores`` worker
    processes of one thread (as the LocalCluster's), with ``worker_config`` in their
    environment; the scheduler listens on ``host``."""
    try:
        from dask_jobqueue import SLURMCluster
    except ImportError as exc:  # pragma: no cover - the slurm and dev extras install it
        raise ImportError('eval.cluster=slurm needs dask-jobqueue: pip install -e ".[slurm]"') \
            from exc
    return SLURMCluster(
        cores=cores, processes=cores, memory=memory, walltime=walltime, queue=queue,
        job_name=SLURM_JOB_NAME, job_script_prologue=_env_exports(worker_config),
        scheduler_options={"host": host, "dashboard_address": dashboard_address},
    )


class DaskEvaluator(Evaluator):
    """Farms evaluations out to Dask workers; reports progress as chunks complete.

    Args:
        domain_cfg: The domain config.
        address: Scheduler address of an existing cluster (None: start a LocalCluster).
        scheduler_file: Scheduler file of an existing cluster.
        n_workers: LocalCluster workers (None: number of cores).
        chunk_size: Solutions per task (default: ``eval.chunk_size``'s, as for the other
            defaults here, from :class:`~sasgen.config.EvalConfig`).
        timeout_s: Per-scenario wall-clock limit (0 disables it).
        dashboard: Start the LocalCluster dashboard on ``host:8787`` (needs bokeh: the
            ``dashboard`` extra).
        host: Interface the LocalCluster (or the SLURMCluster's scheduler) listens on
            (``127.0.0.1``: this machine only).
        cluster: ``"slurm"``: start the workers as SLURM jobs (dask-jobqueue) instead of a
            LocalCluster; the job settings below apply only then.
        jobs: SLURM jobs.
        cores: Worker processes (one thread each) and CPUs per job.
        memory: Memory per job (``2GB``), shared by its workers.
        walltime: Time limit per job (``HH:MM:SS``).
        queue: Partition (None: the cluster's default).
        wait_s: Seconds to wait for all ``jobs * cores`` workers.
    """


    def __init__(
        self,
        *,
        domain_cfg: Any,
        address: str | None = None,
        scheduler_file: str | None = None,
        n_workers: int | None = None,
        chunk_size: int = EvalConfig.chunk_size,
        timeout_s: float = EvalConfig.timeout_s,
        dashboard: bool = EvalConfig.dashboard,
        host: str = EvalConfig.host,
        cluster: str | None = EvalConfig.cluster,
        jobs: int = EvalConfig.jobs,
        cores: int = EvalConfig.cores,
        memory: str = EvalConfig.memory,
        walltime: str = EvalConfig.walltime,
        queue: str | None = EvalConfig.queue,
        wait_s: float = EvalConfig.wait_s,
    ) -> None:
        from distributed import Client, LocalCluster

        self._domain_cfg = domain_cfg_dict(domain_cfg)
        self._chunk = max(1, int(chunk_size))
        self._timeout_s = float(timeout_s)
        self._cluster = None
        # The scheduler, nannies and client log every start, connection and stop at INFO
        # (Hydra's console shows INFO); warnings and errors still show.
        logging.getLogger("distributed").setLevel(max(logging.WARNING,
                                                      logging.getLogger("distributed").level))
        if address or scheduler_file:
            self.client = Client(address=address, scheduler_file=scheduler_file)
        else:
            import dask
            from dask.system import CPU_COUNT  # affinity / cgroup aware

            quiet = _QUIET if not dashboard else {}
            # Without a dashboard the scheduler still serves HTTP (health, metrics): on a free
            # port, not on 8787 (which another cluster may hold: a warning).
            dashboard_address = f"{host}:8787" if dashboard else f"{host}:0"
            with dask.config.set({**_LOCAL, **quiet}):
                if cluster is not None:
                    self._cluster = _slurm_cluster(
                        host=host, dashboard_address=dashboard_address, worker_config=quiet,
                        cores=int(cores), memory=str(memory), walltime=str(walltime),
                        queue=queue)
                else:
                    self._cluster = LocalCluster(
                        n_workers=int(n_workers or CPU_COUNT or 1),
                        threads_per_worker=1,
                        processes=True,
                        host=host,
                        dashboard_address=dashboard_address,
                    )
            self.client = Client(self._cluster)
        self.client.register_worker_callbacks(_worker_setup)
        if cluster is not None:
            self._start_jobs(int(jobs), int(cores), float(wait_s))
        self._expected_workers = self.n_workers

    def _start_jobs(self, jobs: int, cores: int, wait_s: float) -> None:
        """Submits the SLURM jobs and waits until all their workers have joined.

        The job script is first given to ``sbatch --test-only``: a job SLURM refuses (no such
        partition, more memory or time than it allows) fails here with sbatch's reason,
        instead of after ``wait_s`` (dask-jobqueue only logs a failed submission).
        """
        import subprocess
        import tempfile

        with tempfile.NamedTemporaryFile("w", suffix=".sh") as script:
            script.write(self._cluster.job_script())
            script.flush()
            test = subprocess.run(["sbatch", "--test-only", script.name], capture_output=True,
                                  text=True, timeout=60)
        if test.returncode != 0:
            self.close()
            reason = " ".join(test.stderr.split()) or f"exit code {test.returncode}"
            raise RuntimeError(f"eval.cluster=slurm: SLURM refuses the worker job ({reason})")
        self._cluster.scale(jobs=jobs)
        try:
            self.client.wait_for_workers(jobs * cores, timeout=wait_s)
        except TimeoutError as exc:
            joined = self.n_workers
            self.close()  # cancels the jobs
            raise RuntimeError(
                f"eval.cluster=slurm: {joined} of {jobs * cores} Dask workers joined within "
                f"{wait_s:g} s (eval.wait_s); their SLURM jobs may still be pending (squeue -n "
                f"{SLURM_JOB_NAME}) or have failed (their slurm-<jobid>.out in {os.getcwd()})"
            ) from exc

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
        solutions = np.asarray(solutions, dtype=np.float64)
        seeds = np.asarray(seeds)
        bounds = list(range(0, len(solutions), self._chunk))
        futures = [
            self.client.submit(evaluate_chunk, self._domain_cfg, solutions[i : i + self._chunk],
                               seeds[i : i + self._chunk], record, 0.0, pure=False)
            for i in bounds
        ]
        if self.progress is not None:
            for i, fut in zip(bounds, futures):
                fut.add_done_callback(functools.partial(self._chunk_done, len(seeds[i : i + self._chunk])))
        limit = None
        if self._timeout_s > 0:
            # Chunks queue behind each other; allow every chunk its own limit.
            per_worker = -(-len(futures) // max(1, self.n_workers))
            limit = 1.5 * self._timeout_s * self._chunk * per_worker + 2.0
        self._wait(futures, limit)
        not_done = {f for f in futures if not f.done()}
        per_chunk: list[list[ScenarioResult]] = []
        failed: list[tuple[int, int, BaseException]] = []
        stuck_workers: set[str] = set()
        for k, (i, fut) in enumerate(zip(bounds, futures)):
            chunk = solutions[i : i + self._chunk]
            if fut in not_done:
                processing = self.client.processing()
                stuck_workers.update(w for w, keys in processing.items() if fut.key in keys)
                fut.cancel()
                per_chunk.append([ScenarioResult.failure(
                    f"timeout: chunk ran past {limit:.0f} s", scenario=s) for s in chunk])
                continue
            try:
                per_chunk.append(fut.result())
            except Exception as exc:  # noqa: BLE001 - e.g. a worker killed too often
                per_chunk.append([])
                failed.append((k, i, exc))
        # Failed chunks are re-run once every result is fetched: a result stays on the worker
        # that computed it, and a crash in the re-runs would lose it (recomputed beside the
        # crash, even failed as KilledWorker with it).
        for k, i, exc in failed:
            per_chunk[k] = self._one_by_one(solutions[i : i + self._chunk],
                                            seeds[i : i + self._chunk], record, exc)
        results = [r for rs in per_chunk for r in rs]
        if stuck_workers:
            log.warning("restarting hung Dask workers %s", sorted(stuck_workers))
            try:
                self.client.restart_workers(sorted(stuck_workers))
            except Exception as exc:  # noqa: BLE001
                log.error("could not restart workers: %s", exc)
        return results

    def _chunk_done(self, n: int, future: Any) -> None:
        """A chunk finished (or failed): report its scenarios (Dask calls this in a thread)."""
        try:
            self._report(n)
        except Exception:  # noqa: BLE001 - progress must never break an evaluation
            log.debug("progress callback failed", exc_info=True)

    def _one_by_one(self, chunk: np.ndarray, seeds: np.ndarray, record: bool,
                    exc: BaseException) -> list[ScenarioResult]:
        """Re-runs a failed chunk one scenario at a time, so that only the scenario that kills
        its worker (or raises past the domain's own handling) fails: a crash then takes down
        no other scenario's worker."""
        if len(chunk) == 1:
            return [ScenarioResult.failure(f"worker error: {exc!r}", scenario=chunk[0])]
        log.warning("a chunk of %d scenarios failed (%r); re-running them one by one",
                    len(chunk), exc)
        limit = 1.5 * self._timeout_s + 2.0 if self._timeout_s else None
        out: list[ScenarioResult] = []
        for j in range(len(chunk)):
            fut = self.client.submit(evaluate_chunk, self._domain_cfg, chunk[j : j + 1],
                                     seeds[j : j + 1], record, 0.0, pure=False)
            self._wait([fut], limit)
            if not fut.done():
                fut.cancel()
                out.append(ScenarioResult.failure(f"timeout: scenario ran past {limit:.0f} s",
                                                  scenario=chunk[j]))
                continue
            try:
                out.extend(fut.result())
            except Exception as err:  # noqa: BLE001
                out.append(ScenarioResult.failure(f"worker error: {err!r}", scenario=chunk[j]))
        return out

    def _wait(self, futures: list, limit: float | None, *, max_extensions: int = 5) -> None:
        """Waits until every future is done, or ``limit`` seconds pass without a crash.

        A crashed task restarts its worker process, which takes seconds on a loaded machine,
        and a finished chunk whose result lived on the dead worker goes back to pending. That
        delay is not the scenarios' own: while a future of the batch has failed or workers are
        missing, the limit starts again (up to ``max_extensions`` times), so that only a
        scenario that really hangs times out.
        """
        import time

        from distributed import wait

        deadline = None if limit is None else time.monotonic() + limit
        extensions = 0
        while True:
            remaining = None if deadline is None else max(0.1, deadline - time.monotonic())
            try:
                wait(futures, timeout=remaining)
            except TimeoutError:
                pass
            if all(f.done() for f in futures):
                return
            if deadline is None or time.monotonic() < deadline:
                continue  # a done future went back to pending (its worker died): wait again
            crashed = any(f.status == "error" for f in futures)
            if extensions >= max_extensions or not (
                    crashed or self.n_workers < self._expected_workers):
                return  # the futures still pending are handled by the caller
            extensions += 1
            deadline = time.monotonic() + limit
            log.warning("Dask workers crashed or are restarting; extending the time limit")

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            # A nanny whose worker takes over 4 s to exit kills it and warns; at the end of a
            # run that is expected (the workers hold nothing), so it stays off the terminal.
            nanny = logging.getLogger("distributed.nanny")
            level = nanny.level
            nanny.setLevel(logging.ERROR)
            try:
                self._cluster.close()
            finally:
                nanny.setLevel(level)
