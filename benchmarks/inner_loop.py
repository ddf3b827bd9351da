"""SAS / DSAS inner-loop speed on this CPU, float32 vs bfloat16 convolutions, and their fidelity.

    python benchmarks/inner_loop.py [--domain teleop] [--itrs 100] [--rounds 5]
        [--dtypes float32,bfloat16] [--model RUN_DIR/surrogate/model.pt] [--pyribs-baseline]

One inner iteration = 8 emitters x 37 surrogate predictions (+ 8 solution points with their
Jacobians for DSAS) plus pyribs ask/tell (`docs/algorithms.md` §3.2–§3.3, §5). By default the surrogate
is the paper's architecture briefly trained on a synthetic dataset (speed does not depend on the
weights); ``--model`` loads a trained surrogate instead (a run's ``surrogate/model.pt``
artifact; its ``dataset.npz`` next to it is used for the fidelity reference).

Shared VMs change speed by up to ~1.6x from minute to minute, so the variants are run in
alternating rounds and each is reported as the BEST round (what the machine gives when quiet)
and the median round.

Fidelity of bfloat16 (``surrogate.inference.dtype=bfloat16`` or ``auto``): the elites of the
float32 SAS inner loop are re-scored with bf16 convolutions. Printed: the share that stays in
the same surrogate-archive cell, the share that stays in the same downsample block (the blocks
decide which scenarios are evaluated for real, `docs/algorithms.md` §4.4), the number of blocks covered,
and the largest objective change. With ``--model``, the same block agreement of the float32
surrogate against the TRUE measures of its dataset is printed for scale.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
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


def _synthetic_state(domain, search):
    """Trains the surrogate briefly on random data; returns its state dict."""
    rng = np.random.default_rng(0)
    n = 256
    raw = domain.sample_uniform(rng, n)
    grids = rng.dirichlet(np.ones(1024), size=(n, domain.occupancy_channels)).reshape(
        n, domain.occupancy_channels, 32, 32)
    # Smooth targets inside the archive ranges, so that the inner loop fills its archive as
    # with a real surrogate (random targets leave it almost empty: a different regime).
    spec = domain.search_archive
    z = np.tanh(raw - raw.mean(axis=0))
    cols = [0.6 + 0.3 * z[:, 0]]
    for k, (lo, hi) in enumerate(spec.ranges[:2]):
        cols.append(lo + (hi - lo) * (0.5 + 0.4 * z[:, (k + 1) % z.shape[1]]))
    search.dataset.add(domain.surrogate_input(raw.copy()), grids, np.column_stack(cols))
    search.model.train(search.dataset)
    return search.model.state_dict()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--domain", default="teleop")
    ap.add_argument("--itrs", type=int, default=100, help="inner iterations per round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--dtypes", default="float32,bfloat16")
    ap.add_argument("--model", default=None, help="trained surrogate (a run's model.pt)")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    ap.add_argument("--pyribs-baseline", action="store_true",
                    help="also time pyribs' own per-call threadpoolctl wrapper (float32)")
    args = ap.parse_args()

    import torch
    from support import compose_config

    from sasgen.algorithms.registry import algorithm_class
    from sasgen.domains import build_domain
    from sasgen.qd.downsample import block_index
    from sasgen.qd.fast import single_blas_thread
    from sasgen.surrogates import SurrogateDataset, SurrogateScorer

    warnings.filterwarnings("ignore", message=".*was empty before adding solutions.*")
    if args.threads:
        torch.set_num_threads(args.threads)
    dtypes = [d.strip() for d in args.dtypes.split(",") if d.strip()]
    try:
        amx = bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except Exception:  # noqa: BLE001
        amx = False
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, {os.cpu_count()} cores, "
          f"oneDNN bf16 {'yes' if amx else 'NO (bf16 figures are emulated, slow)'}")

    state = torch.load(args.model, map_location="cpu", weights_only=True) if args.model else None
    variants = {}
    for algo in ("sas", "dsas"):
        for dtype in dtypes:
            cfg = compose_config([f"algo={algo}", f"domain={args.domain}", "device=cpu",
                                  "surrogate.training.epochs=10",
                                  f"surrogate.inference.dtype={dtype}"])
            domain = build_domain(cfg.domain)
            search = algorithm_class(cfg.algo)(domain=domain, algo_cfg=cfg.algo,
                                             surrogate_cfg=cfg.surrogate, budget=10_000, seed=0)
            if state is None:
                state = _synthetic_state(domain, search)
            search.model.load_state_dict(state)
            scorer = SurrogateScorer(search.model, domain)
            variants[(algo, dtype, True)] = (search, scorer, search._make_scheduler())
        if args.pyribs_baseline:
            search, scorer, _ = variants[(algo, dtypes[0], True)]
            variants[(algo, dtypes[0], False)] = (search, scorer, search._make_scheduler())

    times: dict = {k: [] for k in variants}
    net_share: dict = {k: [] for k in variants}
    for search, scorer, sched in variants.values():  # warm-up (allocator, JIT)
        with single_blas_thread():
            for _ in range(20):
                search._inner_step(sched, scorer)
    for _ in range(args.rounds):  # alternating rounds: a slow phase hits every variant
        for key, (search, scorer, sched) in variants.items():
            timed = _Timed(scorer)
            t0 = time.perf_counter()
            if key[2]:
                with single_blas_thread():
                    for _ in range(args.itrs):
                        search._inner_step(sched, timed)
            else:
                for _ in range(args.itrs):
                    search._inner_step(sched, timed)
            total = time.perf_counter() - t0
            times[key].append(total / args.itrs)
            net_share[key].append(timed.t / total)

    print(f"{args.domain}: {args.rounds} rounds x {args.itrs} inner iterations "
          f"({'trained model ' + args.model if args.model else 'synthetic surrogate'})")
    for key in variants:
        algo, dtype, fast = key
        best = int(np.argmin(times[key]))
        label = f"{dtype}" + ("" if fast else " (pyribs threadpoolctl per call)")
        print(f"  {algo.upper():4s} {label:42s}: {1 / times[key][best]:6.1f} it/s best, "
              f"{1 / statistics.median(times[key]):6.1f} median "
              f"({1e3 * times[key][best]:.2f} ms/it; networks {100 * net_share[key][best]:.0f}%; "
              f"{variants[key][0].surrogate_archive.stats.num_elites} elites)")
    for algo in ("sas", "dsas"):
        if "float32" in dtypes and "bfloat16" in dtypes:
            ratio = min(times[(algo, "float32", True)]) / min(times[(algo, "bfloat16", True)])
            print(f"  {algo.upper()} bfloat16 / float32 speed: {ratio:.2f}x")

    if "float32" in dtypes and "bfloat16" in dtypes and not args.model:
        print("bfloat16 fidelity: pass --model <run>/surrogate/model.pt for figures on a trained "
              "surrogate (on the synthetic one they mean little)")
    if "float32" in dtypes and "bfloat16" in dtypes and args.model:
        search32, scorer32, _ = variants[("sas", "float32", True)]
        _, scorer16, _ = variants[("sas", "bfloat16", True)]
        domain, arch = search32.domain, search32.surrogate_archive
        sols = arch.data("solution")
        s32, s16 = scorer32.score(sols), scorer16.score(sols)
        c32, c16 = arch.index_of(s32.measures), arch.index_of(s16.measures)
        b32 = block_index(arch, c32, domain.downsample_dims)
        b16 = block_index(arch, c16, domain.downsample_dims)
        print(f"bfloat16 fidelity on the {len(sols)} elites of the float32 SAS inner loop: "
              f"same cell {np.mean(c32 == c16):.0%}, same downsample block "
              f"{np.mean(b32 == b16):.0%}, blocks covered {len(np.unique(b16))} (float32: "
              f"{len(np.unique(b32))}), max |d objective| "
              f"{np.abs(s32.objective - s16.objective).max():.4f}")
        data = Path(args.model).with_name("dataset.npz")
        if data.exists():
            ds = SurrogateDataset.load(data)
            pred = search32.model.predict(ds.inputs)
            extra = np.zeros((len(ds), domain.search_archive.measure_dim - 2))
            truth = np.concatenate([ds.targets[:, 1:3], extra], axis=1)
            guess = np.concatenate([pred[:, 1:3], extra], axis=1)
            blocks = [block_index(arch, arch.index_of(m), domain.downsample_dims)
                      for m in (truth, guess)]
            agree = np.mean(blocks[0] == blocks[1])
            print(f"for scale: float32 surrogate vs the TRUE measures of its own dataset "
                  f"({len(ds)} scenarios, in-sample): same downsample block {agree:.0%}")


if __name__ == "__main__":
    main()
