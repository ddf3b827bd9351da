"""The MIQP repair's work distribution: SCIP nodes, LP iterations and time per solve.

Usage::

    python benchmarks/repair_work.py [--repairs 500] [--seed 0] [--node-limit N]
        [--time-limit 600] [--top 10]

Draws ``--repairs`` CMA-style solutions of Collaboration I (θ = x0 + σ N(0, 1) with x0 = 0,
σ = 1, the start of CMA-MAE's emitters), repairs their goals with :class:`MIQPRepair` under the
given node limit (default: none) and wall-clock safety limit (default 600 s, out of reach), and
records per solve SCIP's node count, LP iterations, SCIP's solving time (wall clock) and the
status. Prints the distribution, the hardest solves, how many exceed the reference's 2 s, and
the smallest node limit that every solve finishing within 2 s fits. This is the measurement
behind ``domain.repair.node_limit`` (`docs/deviations.md` §15, `docs/benchmarks.md` §11).

Node counts and results do not depend on the machine or its load; the times do (run it on a
quiet machine, or read the CPU time column).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sasgen.domains.collab import scenario as S  # noqa: E402
from sasgen.domains.workspace import placement_regions  # noqa: E402
from sasgen.repair import MIQPRepair  # noqa: E402


def goal_sets(n: int, seed: int) -> list[np.ndarray]:
    """Goal positions (3, 2) of ``n`` CMA-style collab1 solutions (x0 = 0, σ = 1, 9-D θ)."""
    rng = np.random.default_rng(seed)
    thetas = rng.normal(size=(n, 9))
    return [S.goal_xy(S.zero_dead(t)) for t in thetas]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repairs", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--node-limit", type=int, default=None)
    parser.add_argument("--time-limit", type=float, default=600.0)
    parser.add_argument("--top", type=int, default=10, help="hardest solves to list")
    parser.add_argument("--json", default=None, help="write the per-solve records here")
    args = parser.parse_args()

    rep = MIQPRepair(
        regions=placement_regions(), time_limit_s=args.time_limit, node_limit=args.node_limit
    )
    rep.repair(np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]))  # one-time SCIP initialisation
    rows = []
    for k, g in enumerate(goal_sets(args.repairs, args.seed)):
        c0 = time.process_time()
        r = rep.repair(g)
        rows.append(
            dict(index=k, status=r.status, ok=r.ok, nodes=r.nodes, lp_iterations=r.lp_iterations,
                 scip_s=r.solver_time_s, wall_s=r.solve_time_s,
                 cpu_s=time.process_time() - c0, cost=r.cost)
        )
    solved = [r for r in rows if r["status"] != "valid_input"]
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    nodes = np.array([r["nodes"] for r in solved])
    scip_t = np.array([r["scip_s"] for r in solved])
    print(f"{args.repairs} CMA-style repairs (seed {args.seed}, node limit {args.node_limit}, "
          f"safety time limit {args.time_limit:g} s): {statuses}")
    if len(solved):
        for name, v in (("nodes", nodes), ("SCIP s", scip_t)):
            print(f"  {name:7s} median {np.median(v):9.4g}  p90 {np.percentile(v, 90):9.4g}  "
                  f"p99 {np.percentile(v, 99):9.4g}  max {v.max():9.4g}")
        print(f"  solves over 2 s of SCIP time: {int(np.sum(scip_t > 2.0))}")
        within = nodes[scip_t <= 2.0]
        print(f"  most nodes of a solve within 2 s: {int(within.max()) if len(within) else 0}")
        print(f"  hardest {args.top} (index, status, nodes, LP iterations, SCIP s, CPU s):")
        for r in sorted(solved, key=lambda r: -r["nodes"])[: args.top]:
            print(f"    {r['index']:5d} {r['status']:10s} {r['nodes']:7d} {r['lp_iterations']:8d} "
                  f"{r['scip_s']:8.3f} {r['cpu_s']:8.3f}")
    if hasattr(os, "getloadavg"):
        print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f)


if __name__ == "__main__":
    main()
