"""Teleop evaluation throughput: serial vs Dask LocalCluster (issue target: >= 1.7x on 2 cores).

    python benchmarks/dask_scaling.py [--n 400] [--workers 2] [--chunk 16] [--rounds 3]

Prints scenarios/s for the serial evaluator and for Dask, and their ratio. The same random
scenarios (and seeds) are used for both, and the results are checked to be identical. Every
Dask worker is warmed up (domain built) before timing and serial and Dask rounds alternate. The
control, plain processes on static slices of the same scenarios, shows what the cores give this
workload with no scheduler at all.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import numpy as np  # noqa: E402
from support import compose_config  # noqa: E402


def _pool_init(domain_cfg: dict) -> None:
    from sasgen.eval.worker import get_domain

    get_domain(domain_cfg)  # build the domain (PyBullet world) once per process


def _pool_eval(job: tuple) -> int:
    from sasgen.eval.worker import evaluate_chunk

    domain_cfg, sols, seeds = job
    return len(evaluate_chunk(domain_cfg, sols, seeds))


def process_pool_time(domain_cfg: dict, sols: np.ndarray, seeds: np.ndarray, workers: int) -> float:
    """Wall time of ``workers`` plain processes, each evaluating a static 1/workers slice.

    The control: what the cores deliver for THIS workload with no scheduler at all (no task
    queue, no load balancing, no result transfer beyond a count). On shared VMs two vCPUs
    often give well under 2x, so the Dask ratio is reported next to this one.
    """
    import multiprocessing as mp

    parts = np.array_split(np.arange(len(sols)), workers)
    jobs = [(domain_cfg, sols[p], seeds[p]) for p in parts]
    with mp.get_context("spawn").Pool(workers, initializer=_pool_init,
                                      initargs=(domain_cfg,)) as pool:
        pool.map(_pool_eval, [(domain_cfg, sols[:2], seeds[:2])] * workers, chunksize=1)
        t0 = time.perf_counter()
        pool.map(_pool_eval, jobs, chunksize=1)
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--chunk", type=int, default=16)
    ap.add_argument("--domain", default="teleop")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved serial/Dask rounds")
    args = ap.parse_args()

    from sasgen.domains import build_domain
    from sasgen.eval import LocalEvaluator
    from sasgen.eval.dask import DaskEvaluator
    from sasgen.eval.local import domain_cfg_dict

    cfg = compose_config([f"domain={args.domain}"]).domain
    domain = build_domain(cfg)
    rng = np.random.default_rng(0)
    sols = domain.sample_uniform(rng, args.n)
    seeds = rng.integers(0, 2**31 - 1, size=args.n)

    serial = LocalEvaluator(domain_cfg=cfg, timeout_s=0)
    serial.evaluate(sols[:4], seeds[:4])  # warm-up: build the domain in this process
    t_serial, t_dask, t_pool = [], [], []
    plain_cfg = domain_cfg_dict(cfg)
    same = True
    # Serial and Dask rounds alternate, so that a slow phase of a shared host hits both sides
    # alike. The cluster only lives during its own rounds: its scheduler and client threads
    # share this process's GIL and would slow the serial rounds down.
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        ref = serial.evaluate(sols, seeds)
        t_serial.append(time.perf_counter() - t0)
        with DaskEvaluator(domain_cfg=cfg, n_workers=args.workers, chunk_size=args.chunk,
                           timeout_s=0) as ev:
            ev.warm_up(sols[:4], seeds[:4])  # every worker builds its domain before timing
            t0 = time.perf_counter()
            out = ev.evaluate(sols, seeds)
            t_dask.append(time.perf_counter() - t0)
        same &= all(a.objective == b.objective and np.array_equal(a.measures, b.measures)
                    for a, b in zip(ref, out))
        t_pool.append(process_pool_time(plain_cfg, sols, seeds, args.workers))
    ratios = [s / d for s, d in zip(t_serial, t_dask)]
    best = min(t_serial) / min(t_dask)
    print(f"domain {args.domain}: {args.n} scenarios, {args.rounds} interleaved rounds")
    print(f"serial : {args.n / min(t_serial):8.1f} scenarios/s best, "
          f"{args.n / statistics.median(t_serial):8.1f} median (1 core)")
    print(f"dask   : {args.n / min(t_dask):8.1f} scenarios/s best, "
          f"{args.n / statistics.median(t_dask):8.1f} median ({args.workers} workers, "
          f"chunk {args.chunk})")
    print(f"speed-up dask/serial: {best:.2f}x best/best, per round "
          + ", ".join(f"{r:.2f}x" for r in ratios)
          + f" (per worker: {best / args.workers:.2f})   identical results: {same}")
    pool_best = min(t_serial) / min(t_pool)
    print(f"control: {args.workers} plain processes on static slices (no scheduler) give "
          f"{pool_best:.2f}x best/best, per round "
          + ", ".join(f"{s / p:.2f}x" for s, p in zip(t_serial, t_pool))
          + f"; Dask reaches {min(t_pool) / min(t_dask):.0%} of that")

if __name__ == "__main__":
    main()
