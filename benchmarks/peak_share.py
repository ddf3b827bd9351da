"""Each surrogate pass as a share of this CPU's own GEMM peak, measured in the same run.

    python benchmarks/peak_share.py [--threads 1] [--domains teleop,collab1] [--rounds 5]
                                    [--profile 8]
    python benchmarks/peak_share.py --compare-threads 1,2   # one run, thread counts alternating

The peak is a float32 GEMM (1024 x 1024 x 1024, ``torch.mm``) on ``--threads`` threads, timed
first. Then, on the paper's surrogate (the real networks of ``conf/surrogate/occupancy.yaml``,
briefly trained on a synthetic dataset: speed does not depend on the weights), each pass of the
SAS / DSAS loop is timed (best of ``--rounds`` rounds: the machine when quiet) and its FLOPs are
counted by ``torch.utils.flop_counter.FlopCounterMode`` on the project's own modules:

- ``occ train step``: one occupancy-net optimizer step on a batch of 64 (forward, KL loss,
  backward, AdamW), as ``SurrogateModel.train`` does it (`docs/surrogate.md` §3);
- ``pred train step``: one downstream-predictor step on a batch of 64;
- ``forward 296``: ``SurrogateScorer.score`` of 296 solutions (8 emitters x 37, one inner ask);
- ``jacobian 8``: ``SurrogateScorer.score_with_jacobian`` of the 8 DSAS solution points;
- ``inner itr``: one whole DSAS inner iteration (pyribs ask/tell included,
  `docs/algorithms.md` §5); its share is its network FLOPs over its wall time, and the line
  also prints the iteration's time against the time of its network passes alone.

Then ``data prep``: what a retrain at ``--prep-n`` samples spends before its first step (adding one
outer iteration's 100 rows, concatenating the dataset, ``torch.as_tensor`` of inputs, grids and
targets; `SurrogateModel.train`), against that retrain's optimizer steps (the preset's 10 epochs
of batches of 64 per network, times the two training steps above): the ceiling of what keeping
the dataset as tensors, or preparing it during the real evaluations, could save.

``--compare-threads 1,2`` instead times every pass (and the GEMM) at each thread count in
alternating rounds of one run (``torch.set_num_threads`` before each round; best round per
count), so the speed-up of a second core comes out as a same-run ratio on a VM whose speed
drifts: does a job alone gain from both cores in training and in the inner loop?

Printed per pass: milliseconds, MFLOP, achieved GFLOP/s and the share of the GEMM peak.
``--profile N`` adds, per pass, the N operators with the most self CPU time
(``torch.profiler``, ``reps`` calls): where a pass that falls short of the peak spends its time.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402
from torch.utils.flop_counter import FlopCounterMode  # noqa: E402

from sasgen.threads import cpu_model  # noqa: E402


def best_time(fn, rounds: int, reps: int) -> float:
    """Best-of-``rounds`` seconds per call of ``fn`` (``reps`` calls per round)."""
    fn()
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        best = min(best, (time.perf_counter() - t0) / reps)
    return best


def flops_of(fn) -> int:
    with FlopCounterMode(display=False) as counter:
        fn()
    return int(counter.get_total_flops())


def gemm_peak(rounds: int) -> float:
    """GFLOP/s of a float32 1024^3 GEMM on the current thread count."""
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    t = best_time(lambda: torch.mm(a, b), rounds, 10)
    return 2 * 1024**3 / t / 1e9


def profile_lines(fn, reps: int, top: int) -> list[str]:
    """The ``top`` operators of ``reps`` calls of ``fn`` by self CPU time, as text lines:
    self ms per call, share of the pass's self time, calls per pass."""
    from torch.profiler import ProfilerActivity, profile

    fn()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(reps):
            fn()
    events = [e for e in prof.key_averages() if e.self_cpu_time_total > 0]
    total = sum(e.self_cpu_time_total for e in events) or 1.0
    events.sort(key=lambda e: e.self_cpu_time_total, reverse=True)
    return [f"{e.key[:40]:<40} {e.self_cpu_time_total / reps / 1e3:8.3f} ms "
            f"{100 * e.self_cpu_time_total / total:5.1f}%  x{e.count / reps:g}"
            for e in events[:top]]


def passes(domain_name: str):
    """The timed passes of one domain: ``{name: (fn, reps)}`` and the search objects."""
    from paper_scale import synthetic_dataset
    from support import compose_config

    from sasgen.algorithms.registry import algorithm_class
    from sasgen.domains import build_domain
    from sasgen.surrogates import SurrogateScorer

    cfg = compose_config(["algo=dsas", f"domain={domain_name}", "device=cpu",
                          "experiment=cpu_preset", "surrogate.training.epochs=2",
                          "surrogate.training.min_steps=0"])
    domain = build_domain(cfg.domain)
    search = algorithm_class(cfg.algo).from_config(cfg, domain)
    rng = np.random.default_rng(0)
    search.dataset = synthetic_dataset(domain, 512, rng)
    model = search.model
    model.train(search.dataset)
    scorer = SurrogateScorer(model, domain)
    x = torch.as_tensor(domain.surrogate_input(domain.sample_uniform(rng, 64)),
                        dtype=torch.float32)
    grids = torch.as_tensor(search.dataset.grids[:64])
    y = torch.randn(64, 3)
    from sasgen.surrogates.fast_train import occupancy_forward, predict_forward

    kl, mse = torch.nn.KLDivLoss(reduction="batchmean"), torch.nn.MSELoss()

    def occ_step():
        model.occ_net.train()
        loss = kl(occupancy_forward(model.occ_net, x), grids)
        model.occ_opt.zero_grad(set_to_none=True)
        loss.backward()
        model.occ_opt.step()

    with torch.no_grad():
        model.occ_net.eval()
        grid_pred = model.occ_net(x)

    def pred_step():
        model.pred_net.train()
        loss = mse(predict_forward(model.pred_net, x, grid_pred), y)
        model.pred_opt.zero_grad(set_to_none=True)
        loss.backward()
        model.pred_opt.step()

    sols296 = domain.sample_uniform(rng, 296)
    sols8 = domain.sample_uniform(rng, 8)
    sched = search._make_scheduler()
    model._eval()
    out = {
        "occ train step": (occ_step, 20),
        "pred train step": (pred_step, 20),
        "forward 296": (lambda: scorer.score(sols296), 20),
        "jacobian 8": (lambda: scorer.score_with_jacobian(sols8), 20),
        "inner itr": (lambda: search._inner_step(sched, scorer), 20),
    }
    return out, model


def prep_seconds(domain_name: str, n: int, rounds: int) -> float:
    """Seconds of a retrain's data preparation at ``n`` samples (see the module docstring)."""
    from paper_scale import synthetic_dataset
    from support import compose_config

    from sasgen.domains import build_domain
    from sasgen.surrogates import SurrogateDataset

    domain = build_domain(compose_config([f"domain={domain_name}"]).domain)
    rng = np.random.default_rng(1)
    base, new = synthetic_dataset(domain, n - 100, rng), synthetic_dataset(domain, 100, rng)
    best = float("inf")
    for _ in range(rounds):
        ds = SurrogateDataset.concatenate([base])
        ds.inputs  # noqa: B018  (the previous retrain's cache)
        t0 = time.perf_counter()
        ds.add(new.inputs, new.grids, new.targets)
        torch.as_tensor(ds.inputs), torch.as_tensor(ds.targets), torch.as_tensor(ds.grids)
        best = min(best, time.perf_counter() - t0)
    return best


def alternating_best(fn, counts: list[int], rounds: int, reps: int) -> dict[int, float]:
    """Best seconds per call of ``fn`` at each thread count, the counts alternating per round."""
    best = {c: float("inf") for c in counts}
    for c in counts:  # warm every count's pools first
        torch.set_num_threads(c)
        fn()
    for _ in range(rounds):
        for c in counts:
            torch.set_num_threads(c)
            t0 = time.perf_counter()
            for _ in range(reps):
                fn()
            best[c] = min(best[c], (time.perf_counter() - t0) / reps)
    return best


def compare_threads(domains: list[str], counts: list[int], rounds: int) -> None:
    """Prints every pass's best time per thread count and the speed-up over the first count."""
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    head = " ".join(f"{f'{c}t ms':>9}" for c in counts)
    gains = " ".join(f"{f'x{c}t':>6}" for c in counts[1:])
    gemm = alternating_best(lambda: torch.mm(a, b), counts, rounds, 10)
    print(f"{cpu_model()}, {os.cpu_count()} logical CPUs, torch {torch.__version__}; "
          f"thread counts {counts} alternating, best of {rounds} rounds")
    print(f"{'GEMM 1024^3':<24} {' '.join(f'{gemm[c] * 1e3:9.2f}' for c in counts)} "
          f"{' '.join(f'{gemm[counts[0]] / gemm[c]:6.2f}' for c in counts[1:])}")
    for name in domains:
        table, _ = passes(name)
        print(f"\n{name + ':':<9}{'pass':<15} {head} {gains}")
        for pass_name, (fn, reps) in table.items():
            best = alternating_best(fn, counts, rounds, reps)
            print(f"{'':<9}{pass_name:<15} {' '.join(f'{best[c] * 1e3:9.2f}' for c in counts)} "
                  f"{' '.join(f'{best[counts[0]] / best[c]:6.2f}' for c in counts[1:])}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--domains", default="teleop,collab1")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--prep-n", type=int, default=3000,
                    help="dataset size of the data-prep line (default 3000)")
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="also print each pass's N operators with the most self CPU time")
    ap.add_argument("--compare-threads", default="", metavar="1,2",
                    help="time every pass at these thread counts, alternating, in one run")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", message=".*was empty before adding solutions.*")
    if args.compare_threads:
        counts = [int(c) for c in args.compare_threads.split(",")]
        compare_threads(args.domains.split(","), counts, args.rounds)
        return
    torch.set_num_threads(args.threads)
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    peak = gemm_peak(args.rounds)
    print(f"{cpu_model()}, {os.cpu_count()} logical CPUs, torch {torch.__version__}, "
          f"{torch.get_num_threads()} thread(s)")
    print(f"GEMM peak (fp32 1024^3, same run): {peak:.1f} GFLOP/s")
    for name in args.domains.split(","):
        table, model = passes(name)
        print(f"\n{name}: {'pass':<16} {'ms':>8} {'MFLOP':>9} {'GFLOP/s':>8} {'of peak':>8}")
        net_s = 0.0
        step_s = 0.0
        for pass_name, (fn, reps) in table.items():
            flops = flops_of(fn)
            t = best_time(fn, args.rounds, reps)
            rate = flops / t / 1e9
            extra = ""
            if pass_name == "inner itr":
                extra = f"   ({t / net_s:.2f}x its network passes)" if net_s else ""
            elif pass_name in ("forward 296", "jacobian 8"):
                net_s += t
            else:
                step_s += t
            print(f"{'':<{len(name) + 2}}{pass_name:<16} {t * 1e3:8.2f} {flops / 1e6:9.1f} "
                  f"{rate:8.2f} {100 * rate / peak:7.1f}%{extra}")
            if args.profile:
                for line in profile_lines(fn, reps, args.profile):
                    print(f"{'':<{len(name) + 6}}{line}")
        prep = prep_seconds(name, args.prep_n, args.rounds)
        steps = 10 * -(-args.prep_n // 64)
        print(f"{'':<{len(name) + 2}}{'data prep':<16} {prep * 1e3:8.2f} ms at n={args.prep_n}: "
              f"{100 * prep / (steps * step_s):.2f}% of that retrain's {steps} x 2 steps "
              f"({steps * step_s:.1f} s)")


if __name__ == "__main__":
    main()
