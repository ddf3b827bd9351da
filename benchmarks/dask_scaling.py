"""Teleop evaluation throughput: serial vs Dask LocalCluster (issue target: >= 1.7x on 2 cores).

    python benchmarks/dask_scaling.py [--n 400] [--workers 2] [--chunk 4]

Prints scenarios/s for the serial evaluator and for Dask, and their ratio. The same random
scenarios (and seeds) are used for both, and the results are checked to be identical.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import numpy as np  # noqa: E402
from support import compose_config  # noqa: E402


def _burn(n: int) -> float:
    t0 = time.perf_counter()
    s = 0
    for i in range(n):
        s += i * i
    return time.perf_counter() - t0


def machine_ceiling(workers: int, n: int = 10_000_000) -> float:
    """Speed-up of ``workers`` processes of pure Python over one: what the cores really give.

    On shared VMs two vCPUs often deliver well under 2x (measured here: 1.43x-1.99x between
    runs), so the Dask ratio is reported next to this control.
    """
    import multiprocessing as mp

    t_serial = sum(_burn(n) for _ in range(workers))
    with mp.get_context("spawn").Pool(workers) as pool:
        pool.map(_burn, [1000] * workers)  # start-up
        t0 = time.perf_counter()
        pool.map(_burn, [n] * workers)
        t_par = time.perf_counter() - t0
    return t_serial / t_par


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--chunk", type=int, default=16)
    ap.add_argument("--domain", default="teleop")
    args = ap.parse_args()

    from sasgen.domains import build_domain
    from sasgen.eval import SerialEvaluator
    from sasgen.eval.dask import DaskEvaluator

    cfg = compose_config([f"domain={args.domain}"]).domain
    domain = build_domain(cfg)
    rng = np.random.default_rng(0)
    sols = domain.sample_uniform(rng, args.n)
    seeds = rng.integers(0, 2**31 - 1, size=args.n)

    serial = SerialEvaluator(domain_cfg=cfg, timeout_s=0)
    serial.evaluate(sols[:4], seeds[:4])  # warm-up: build the domain in this process
    t0 = time.perf_counter()
    ref = serial.evaluate(sols, seeds)
    t_serial = time.perf_counter() - t0

    with DaskEvaluator(domain_cfg=cfg, n_workers=args.workers, chunk_size=args.chunk,
                       timeout_s=0) as ev:
        ev.evaluate(sols[: 4 * args.workers], seeds[: 4 * args.workers])  # warm-up workers
        t0 = time.perf_counter()
        out = ev.evaluate(sols, seeds)
        t_dask = time.perf_counter() - t0
    same = all(a.objective == b.objective and np.array_equal(a.measures, b.measures)
               for a, b in zip(ref, out))
    print(f"domain {args.domain}: {args.n} scenarios")
    print(f"serial : {args.n / t_serial:8.1f} scenarios/s (1 core)")
    print(f"dask   : {args.n / t_dask:8.1f} scenarios/s ({args.workers} workers, chunk {args.chunk})")
    print(f"speed-up dask/serial: {t_serial / t_dask:.2f}x  (per worker: "
          f"{t_serial / t_dask / args.workers:.2f})   identical results: {same}")
    ceiling = machine_ceiling(args.workers)
    print(f"control: {args.workers} pure-Python processes give {ceiling:.2f}x on this machine; "
          f"Dask reaches {t_serial / t_dask / ceiling:.0%} of that")


if __name__ == "__main__":
    main()
