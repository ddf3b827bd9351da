"""Projected wall time of a paper-scale SAS / DSAS run on this machine, from its real pieces.

    python benchmarks/paper_scale.py [--domains teleop,collab1] [--threads 1] [--epochs 2]
        [--inner-itrs 100] [--evals 40]

A paper-scale run (paper Sec. 5, App. A) is 10,000 real evaluations: 100 uniform initial
scenarios, then outer iterations that each (a) retrain both surrogate networks for 100 epochs
on every evaluation so far, (b) run 10,000 inner iterations on the surrogate, (c) evaluate up
to 100 downsampled elites. This script times each piece with the project's own code paths:

- retrain: ``SurrogateModel.train`` on synthetic datasets of 1,000 / 5,000 / 10,000 scenarios for
  ``--epochs`` epochs; the per-epoch cost is fitted as ``a + b·n`` and summed over the 99
  retrains of 100 epochs at n = 100, 200, ..., 9,900;
- inner loop: ``--inner-itrs`` iterations of the real pyribs scheduler and surrogate scorer
  (``SurrogateAssistedSearch._inner_step``), times 10,000 x 99;
- evaluations: ``--evals`` uniform scenarios of the real domain on one core, times 10,000.

It assumes 100 picks per outer iteration (every downsample block covered); fewer picks mean more
outer iterations, so the projection is a lower bound. Thread count as given (default: 1, the
setting of one job beside others).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

BUDGET, INITIAL, PER_ITR, INNER, EPOCHS = 10_000, 100, 100, 10_000, 100


def synthetic_dataset(domain, n: int, rng: np.random.Generator):
    """Uniform scenarios with random occupancy grids and smooth targets (speed only)."""
    from sasgen.surrogates import SurrogateDataset

    raw = domain.sample_uniform(rng, n)
    c = domain.occupancy_channels
    grids = rng.dirichlet(np.ones(1024), size=(n, c)).reshape(n, c, 32, 32).astype(np.float32)
    z = np.tanh(raw - raw.mean(axis=0))
    spec = domain.search_archive
    cols = [0.6 + 0.3 * z[:, 0]]
    for k, (lo, hi) in enumerate(spec.ranges[:2]):
        cols.append(lo + (hi - lo) * (0.5 + 0.4 * z[:, (k + 1) % z.shape[1]]))
    ds = SurrogateDataset(solution_dim=domain.solution_dim, occupancy_channels=c)
    ds.add(domain.surrogate_input(raw.copy()), grids, np.column_stack(cols))
    return ds


def time_retrains(cfg, domain, sizes, epochs: int, device: str = "cpu"
                  ) -> tuple[float, float, dict[int, float]]:
    """Per-epoch retrain cost ``a + b·n`` (seconds, both networks) from real train() calls."""
    from sasgen.surrogates import SurrogateModel

    rng = np.random.default_rng(0)
    per_epoch = {}
    for n in sizes:
        ds = synthetic_dataset(domain, n, rng)
        model = SurrogateModel(solution_dim=domain.solution_dim,
                               occupancy_channels=domain.occupancy_channels,
                               objective_norm=domain.objective_norm,
                               cfg={**cfg, "training": {**cfg["training"], "epochs": epochs}},
                               device=device, seed=0)
        model.train(synthetic_dataset(domain, 128, rng))  # warm-up (allocator, oneDNN)
        t0 = time.perf_counter()
        model.train(ds)
        per_epoch[n] = (time.perf_counter() - t0) / epochs
    ns = np.array(sorted(per_epoch), dtype=float)
    b, a = np.polyfit(ns, [per_epoch[int(n)] for n in ns], 1)
    return float(a), float(b), per_epoch


def time_inner(algo: str, domain_name: str, itrs: int, device: str = "cpu") -> float:
    """Seconds per inner iteration of the real SAS / DSAS loop (synthetic surrogate)."""
    from support import compose_config

    from sasgen.algorithms.registry import algorithm_class
    from sasgen.domains import build_domain
    from sasgen.qd.fast import single_blas_thread
    from sasgen.surrogates import SurrogateScorer

    cfg = compose_config([f"algo={algo}", f"domain={domain_name}", f"device={device}",
                          "surrogate.training.epochs=10"])
    domain = build_domain(cfg.domain)
    search = algorithm_class(cfg.algo)(domain=domain, algo_cfg=cfg.algo,
                                     surrogate_cfg=cfg.surrogate, budget=BUDGET, seed=0,
                                     device=device)
    rng = np.random.default_rng(1)
    search.dataset = synthetic_dataset(domain, 256, rng)
    search.model.train(search.dataset)
    scorer = SurrogateScorer(search.model, domain)
    sched = search._make_scheduler()
    best = float("inf")
    with single_blas_thread(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*was empty before adding solutions.*")
        for _ in range(20):
            search._inner_step(sched, scorer)
        for _ in range(3):  # best of 3 rounds (shared machines)
            t0 = time.perf_counter()
            for _ in range(itrs):
                search._inner_step(sched, scorer)
            best = min(best, (time.perf_counter() - t0) / itrs)
    return best


def time_evals(domain, n: int) -> float:
    rng = np.random.default_rng(2)
    sols = domain.sample_uniform(rng, n)
    domain.evaluate(sols[0], seed=0)
    t0 = time.perf_counter()
    for i, s in enumerate(sols):
        domain.evaluate(s, seed=i)
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domains", default="teleop,collab1")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--epochs", type=int, default=2, help="epochs per timed retrain")
    ap.add_argument("--sizes", default="1000,5000,10000")
    ap.add_argument("--inner-itrs", type=int, default=100)
    ap.add_argument("--evals", type=int, default=40)
    ap.add_argument("--device", default="cpu", help="surrogate device: cpu | cuda")
    args = ap.parse_args()

    import torch
    from omegaconf import OmegaConf
    from support import compose_config

    from sasgen.domains import build_domain
    from sasgen.surrogates.device import bf16_conv_supported

    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread(s), "
          f"bf16 convolutions: {bf16_conv_supported('cpu')}; surrogate on {args.device}; "
          "paper settings, float32")
    sizes = [int(s) for s in args.sizes.split(",")]
    outer = -(-(BUDGET - INITIAL) // PER_ITR)
    rows = []
    for name in args.domains.split(","):
        cfg = compose_config(["algo=dsas", f"domain={name}", "device=cpu"])
        domain = build_domain(cfg.domain)
        sur = OmegaConf.to_container(cfg.surrogate, resolve=True)
        a, b, per_epoch = time_retrains(sur, domain, sizes, args.epochs, args.device)
        figures = ", ".join(f"{n:,}: {t:.2f} s" for n, t in per_epoch.items())
        print(f"\n== {name}: retrain per epoch (both nets) {figures}; fit {a:.3f} + {b * 1e3:.3f} ms·n")
        retrain = sum(EPOCHS * (a + b * PER_ITR * k) for k in range(1, outer + 1))
        t_eval = time_evals(domain, args.evals if name.startswith("teleop") else max(5, args.evals // 4))
        evals = BUDGET * t_eval
        print(f"  evaluation {1e3 * t_eval:.1f} ms/scenario ({1 / t_eval:.1f}/s on one core)")
        for algo in ("dsas", "sas"):
            t_it = time_inner(algo, name, args.inner_itrs, args.device)
            inner = outer * INNER * t_it
            total = retrain + inner + evals
            print(f"  {algo.upper():4s} inner loop {1 / t_it:6.1f} it/s")
            rows.append((name, algo, retrain, inner, evals, total))
    print(f"\nProjected paper-scale run ({BUDGET:,} evaluations, {outer} outer iterations x "
          f"({EPOCHS}+{EPOCHS} epochs, {INNER:,} inner iterations), serial evaluations):")
    print("| domain | algorithm | retrains (h) | inner loops (h) | evaluations (h) | total (h) |")
    print("|---|---|---|---|---|---|")
    for name, algo, retrain, inner, evals, total in rows:
        print(f"| {name} | {algo.upper()} | {retrain / 3600:.2f} | {inner / 3600:.2f} | "
              f"{evals / 3600:.2f} | {total / 3600:.2f} |")
    for name, algo, *_, total in rows:
        if name == "teleop" and algo == "dsas":
            verdict = "meets" if total <= 3 * 3600 else "misses"
            print(f"teleop DSAS: {total / 3600:.2f} h, {verdict} the 3 h target")


if __name__ == "__main__":
    main()
