"""SAS / DSAS inner-loop speed on this CPU, with the share spent in the networks vs pyribs.

    python benchmarks/inner_loop.py [--domain teleop] [--itrs 300] [--threads N]

One inner iteration = 8 emitters x 37 surrogate predictions (+ 8 solution points with their
Jacobians for DSAS) plus pyribs ask/tell (`search.md` §2.1-§2.2, §4). The surrogate is the
paper's architecture, briefly trained on a synthetic dataset (speed does not depend on the
weights). Prints iterations/s and the time split, for pyribs' own per-call threadpoolctl
wrapper (baseline) and for sasgen's single-BLAS-thread context.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import numpy as np  # noqa: E402


class _Timed:
    """Wraps a scorer and accumulates the time spent in the networks."""

    def __init__(self, scorer):
        self.scorer, self.t = scorer, 0.0

    def score(self, x):
        t0 = time.perf_counter()
        out = self.scorer.score(x)
        self.t += time.perf_counter() - t0
        return out

    def score_with_jacobian(self, x):
        t0 = time.perf_counter()
        out = self.scorer.score_with_jacobian(x)
        self.t += time.perf_counter() - t0
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domain", default="teleop")
    ap.add_argument("--itrs", type=int, default=300)
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    args = ap.parse_args()

    import torch
    from support import compose_config

    from sasgen.algorithms.surrogate_assisted import SurrogateAssistedSearch
    from sasgen.domains import build_domain
    from sasgen.qd.fast import single_blas_thread
    from sasgen.surrogates import SurrogateScorer

    if args.threads:
        torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, {os.cpu_count()} cores")
    for algo in ("sas", "dsas"):
        cfg = compose_config([f"algo={algo}", f"domain={args.domain}", "device=cpu",
                              "surrogate.training.epochs=1"])
        domain = build_domain(cfg.domain)
        search = SurrogateAssistedSearch(domain=domain, algo_cfg=cfg.algo,
                                         surrogate_cfg=cfg.surrogate, budget=10_000, seed=0)
        rng = np.random.default_rng(0)
        n = 256
        raw = domain.sample_uniform(rng, n)
        grids = rng.dirichlet(np.ones(1024), size=(n, domain.occupancy_channels)).reshape(
            n, domain.occupancy_channels, 32, 32)
        targets = np.column_stack([rng.uniform(0, 1, n), rng.uniform(0.05, 0.3, n),
                                   rng.uniform(0, 1, n)])
        search.dataset.add(domain.surrogate_input(raw.copy()), grids, targets)
        search.model.train(search.dataset)
        for label, fast in (("pyribs wrapper (baseline)", False), ("single BLAS thread", True)):
            timed = _Timed(SurrogateScorer(search.model, domain))
            scheduler = search._make_scheduler()
            for _ in range(20):  # warm-up (numba JIT, allocator)
                search._inner_step(scheduler, timed)
            timed.t = 0.0
            t0 = time.perf_counter()
            if fast:
                with single_blas_thread():
                    for _ in range(args.itrs):
                        search._inner_step(scheduler, timed)
            else:
                for _ in range(args.itrs):
                    search._inner_step(scheduler, timed)
            total = time.perf_counter() - t0
            print(f"{algo.upper():4s} {args.domain:8s} {label:26s}: {args.itrs / total:7.1f} it/s "
                  f"({1e3 * total / args.itrs:.2f} ms/it; networks {100 * timed.t / total:.0f}%, "
                  f"pyribs + glue {100 * (1 - timed.t / total):.0f}%)")


if __name__ == "__main__":
    main()
