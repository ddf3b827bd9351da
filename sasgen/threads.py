"""How many threads a job's torch, BLAS and OpenMP pools get (README, "Threads").

A surrogate run spends most of its time in small tensor ops. On a loaded machine a pool wider
than the CPUs the job really owns makes them several times slower (threads wait on each other
and on the other jobs), so by default a job uses the CPUs it actually has:

1. an explicit ``threads=N`` (N >= 1) wins;
2. under SLURM, ``SLURM_CPUS_PER_TASK``;
3. inside a sweep whose launcher runs jobs side by side, the launcher's share: ``available //
   n_jobs`` for joblib (``hydra/launcher=local_parallel``), ``cpus_per_task`` for submitit;
4. otherwise the CPUs the process may run on (its affinity mask, capped by a cgroup CPU
   quota), less the CPUs of its affinity set that other processes keep busy when the job
   starts (:func:`busy_cpus`, measured over a fraction of a second; not under a cgroup quota,
   where /proc/stat shows the host's load), and at least one.

Only the evaluation children follow this count; the search process always runs one thread
(:func:`apply_threads`), so the archive is the same whatever the count, and so whatever the load
(``tests/test_threads.py``).
"""

from __future__ import annotations

import logging
import math
import os
import time
from pathlib import Path
from typing import Any

__all__ = ["apply_threads", "available_cpus", "busy_cpus", "job_threads"]

log = logging.getLogger("sasgen")

#: Environment variables that size the OpenMP / BLAS pools of child processes.
_POOL_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _cgroup_quota(root: Path = Path("/sys/fs/cgroup")) -> int | None:
    """CPUs allowed by a cgroup v2 (``cpu.max``) or v1 (``cpu.cfs_quota_us``) quota, if any."""
    try:
        text = (root / "cpu.max").read_text().split()
        if text and text[0] != "max":
            return max(1, math.ceil(int(text[0]) / int(text[1])))
    except (OSError, ValueError, IndexError):
        pass
    try:
        quota = int((root / "cpu" / "cpu.cfs_quota_us").read_text())
        period = int((root / "cpu" / "cpu.cfs_period_us").read_text())
        if quota > 0 and period > 0:
            return max(1, math.ceil(quota / period))
    except (OSError, ValueError):
        pass
    return None


def available_cpus() -> int:
    """CPUs this process may use: its affinity mask, capped by a cgroup quota."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    quota = _cgroup_quota()
    return max(1, min(n, quota) if quota else n)


def _own_cpus() -> set[int] | None:
    """The CPU numbers of this process's affinity mask, or None where it cannot be read."""
    try:
        return set(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None


def _cpu_times(stat: Path, cpus: set[int] | None = None) -> tuple[int, int]:
    """(all, idle) jiffies (idle + iowait) summed over the ``/proc/stat`` lines of ``cpus``
    (``cpuN``), or of the machine's first, aggregate line where ``cpus`` is None."""
    lines = stat.read_text().splitlines()
    if cpus is None:
        rows = [lines[0]]
    else:
        rows = [ln for ln in lines
                if ln.startswith("cpu") and ln[3:4].isdigit() and int(ln.split()[0][3:]) in cpus]
        if not rows:
            raise ValueError("no /proc/stat line for the job's CPUs")
    total = idle = 0
    for row in rows:
        vals = [int(v) for v in row.split()[1:9]]
        total += sum(vals)
        idle += vals[3] + (vals[4] if len(vals) > 4 else 0)
    return total, idle


def busy_cpus(window_s: float = 0.3, stat: Path = Path("/proc/stat")) -> float | None:
    """CPUs of this job's own set (its affinity mask) that the machine's processes keep busy,
    averaged over ``window_s`` seconds (Linux ``/proc/stat``), or None where that cannot be
    read. Measured at a job's start, before it starts any work of its own, it is the load of
    the other processes on the job's CPUs: under ``taskset`` or a CPU set, load on the rest of
    the host does not count."""
    cpus = _own_cpus()
    try:
        all0, idle0 = _cpu_times(stat, cpus)
        time.sleep(window_s)
        all1, idle1 = _cpu_times(stat, cpus)
    except (OSError, ValueError, IndexError):
        return None
    if all1 <= all0:
        return None
    return (1.0 - (idle1 - idle0) / (all1 - all0)) * (len(cpus) if cpus else os.cpu_count() or 1)


def _launcher_share(launcher: Any, available: int) -> int | None:
    """Threads per job for a Hydra launcher config that runs jobs side by side, else None."""
    if launcher is None:
        return None
    target = str(launcher.get("_target_", ""))
    if "Joblib" in target:
        n_jobs = int(launcher.get("n_jobs") or 1)
        if n_jobs < 0:  # joblib: -1 = all CPUs, -2 = all but one, ...
            n_jobs = max(1, available + 1 + n_jobs)
        return max(1, available // max(1, n_jobs))
    if "submitit" in target:
        cpus = launcher.get("cpus_per_task")
        return max(1, min(int(cpus), available)) if cpus else 1
    return None


def job_threads(explicit: int | None = None, *, launcher: Any = None,
                env: dict[str, str] | None = None) -> tuple[int, str]:
    """The thread count of this job and where it came from.

    Args:
        explicit: ``threads`` from the config (None or 0 = decide here).
        launcher: The Hydra launcher config of a multirun job (``HydraConfig.get().launcher``),
            None for a single run.
        env: Environment to read ``SLURM_CPUS_PER_TASK`` from (default ``os.environ``).

    Returns:
        ``(threads, source)`` with source ``explicit`` | ``slurm`` | ``launcher`` | ``cpus`` |
        ``load`` (the CPUs less those other processes keep busy).
    """
    if explicit:
        return int(explicit), "explicit"
    env = os.environ if env is None else env
    available = available_cpus()
    slurm = env.get("SLURM_CPUS_PER_TASK")
    if slurm and slurm.isdigit() and int(slurm) > 0:
        return int(slurm), "slurm"
    share = _launcher_share(launcher, available)
    if share is not None:
        return share, "launcher"
    # Under a cgroup CPU quota (a container) /proc/stat shows the whole host's load, which
    # says nothing of the job's share: no load rule there.
    busy = busy_cpus() if _cgroup_quota() is None else None
    if busy is not None and round(busy) >= 1 and available > 1:
        n = max(1, available - round(busy))
        if n < available:
            log.info("threads: %d of %d CPUs (%.1f CPUs busy with other work; threads=N "
                     "overrides)", n, available, busy)
            return n, "load"
    return available, "cpus"


def apply_threads(n: int) -> None:
    """Sizes the pools of a job with ``n`` threads: ONE torch and BLAS thread in this process,
    ``n`` for its evaluation children.

    The search process (the surrogate's training and inference, the emitters' linear algebra)
    always runs single-threaded, whatever ``n`` is: a multi-threaded reduction rounds
    differently at every pool size, and a surrogate run's archive follows every rounding of its
    training, so a thread count that followed the machine or the launcher would change the
    archive (README, "Threads"; ``tests/test_threads.py``). The job's ``n`` CPUs
    go to ``eval=local``'s ``n`` evaluation children, each of which is deterministic per
    scenario. Child processes (Dask workers, DataLoader workers) inherit ``n`` through the
    ``OMP_NUM_THREADS`` family unless those are already set.
    """
    import torch
    from threadpoolctl import threadpool_limits

    n = max(1, int(n))
    torch.set_num_threads(1)
    threadpool_limits(limits=1)
    for key in _POOL_ENV:
        os.environ.setdefault(key, str(n))
    log.debug("threads: %d (search process: 1)", n)


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; the platform's processor string elsewhere):
    runs tag it next to their times (``sasgen.cpu_model``)."""
    import platform

    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
