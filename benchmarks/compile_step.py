"""Does ``torch.compile`` speed up the surrogate's training step on this CPU? (issue 11)

Times one training step (forward, backward, AdamW step) at batch 64 of the paper's occupancy
network and predictor (`conf/surrogate/occupancy.yaml`), eager (the fast layer forms,
``training.fast_layers``) against ``torch.compile`` (inductor) of the same forward and loss, in
alternating rounds on one thread, and checks that both give the same losses over 20 steps from
the same weights. Prints the compile time, the best-round step times and their ratio.

    python benchmarks/compile_step.py [--threads 1] [--rounds 5]
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sasgen.surrogates import SurrogateModel  # noqa: E402
from sasgen.surrogates.fast_train import occupancy_forward, predict_forward  # noqa: E402


def _steps(fwd, opt, n):
    losses = []
    for _ in range(n):
        loss = fwd()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return losses


def _best_ms(fwd, opt, reps=20):
    t0 = time.perf_counter()
    _steps(fwd, opt, reps)
    return (time.perf_counter() - t0) / reps * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    model = SurrogateModel(solution_dim=9, occupancy_channels=1, objective_norm=10.0,
                           device="cpu", seed=0)
    rng = np.random.default_rng(0)
    x = torch.as_tensor(rng.uniform(-1, 1, (64, 9)).astype(np.float32))
    g = torch.as_tensor(rng.dirichlet(np.ones(1024), 64).reshape(64, 1, 32, 32).astype(np.float32))
    y = torch.as_tensor(rng.normal(size=(64, 3)).astype(np.float32))
    with torch.no_grad():
        gp = model.occ_net.eval()(x)
    kl, mse = torch.nn.KLDivLoss(reduction="batchmean"), torch.nn.MSELoss()

    def nets():
        occ, pred = copy.deepcopy(model.occ_net).train(), copy.deepcopy(model.pred_net).train()
        return (occ, torch.optim.AdamW(occ.parameters(), lr=1e-4, weight_decay=0.01),
                pred, torch.optim.AdamW(pred.parameters(), lr=1e-4, weight_decay=0.01))

    variants = {}
    occ, occ_opt, pred, pred_opt = nets()
    variants["eager"] = ((lambda: kl(occupancy_forward(occ, x), g), occ_opt),
                         (lambda: mse(predict_forward(pred, x, gp), y), pred_opt))
    c_occ, c_occ_opt, c_pred, c_pred_opt = nets()
    occ_loss = torch.compile(lambda: kl(occupancy_forward(c_occ, x), g))
    pred_loss = torch.compile(lambda: mse(predict_forward(c_pred, x, gp), y))
    t0 = time.perf_counter()
    eq_occ = (_steps(variants["eager"][0][0], occ_opt, 20), _steps(occ_loss, c_occ_opt, 20))
    eq_pred = (_steps(variants["eager"][1][0], pred_opt, 20), _steps(pred_loss, c_pred_opt, 20))
    compile_s = time.perf_counter() - t0
    variants["compiled"] = ((occ_loss, c_occ_opt), (pred_loss, c_pred_opt))
    dev_occ = max(abs(a - b) / max(abs(a), 1e-12) for a, b in zip(*eq_occ))
    dev_pred = max(abs(a - b) / max(abs(a), 1e-12) for a, b in zip(*eq_pred))
    times = {k: ([], []) for k in variants}
    for _ in range(args.rounds):
        for k, ((fo, oo), (fp, op)) in variants.items():
            times[k][0].append(_best_ms(fo, oo))
            times[k][1].append(_best_ms(fp, op))
    print(f"torch {torch.__version__}, {args.threads} thread(s); compile + 2 x 20 steps: "
          f"{compile_s:.1f} s")
    print(f"same losses over 20 steps: max relative difference occ {dev_occ:.1e}, "
          f"pred {dev_pred:.1e}")
    for k, (to, tp) in times.items():
        print(f"  train step {k:9s} (batch 64): occ {min(to):6.2f} ms | pred {min(tp):6.2f} ms"
              f"  (median {np.median(to):.2f} | {np.median(tp):.2f})")
    print(f"  compiled / eager time: occ {min(times['compiled'][0]) / min(times['eager'][0]):.2f}, "
          f"pred {min(times['compiled'][1]) / min(times['eager'][1]):.2f} (target: 4 ms each)")


if __name__ == "__main__":
    main()
