"""Surrogate scoring on a loaded machine: torch's default pool vs the job's own thread count.

    python benchmarks/threads_under_load.py [--load 1] [--rounds 5]
    python benchmarks/threads_under_load.py --run [--load 1]     # whole short DSAS runs

Starts ``--load`` busy processes (pure-Python spin loops, like another job on the machine),
then times ``SurrogateScorer.score`` at batch 296 (one SAS inner iteration) with 1 thread, with
torch's default (all cores) and with the count sasgen picks for a job (``sasgen.threads``), in
alternating rounds. Prints the best and median ms per call and the ratio to 1 thread.

``--run`` times whole short runs instead (DSAS, teleop, ``experiment=fast``, 400 evaluations,
seed 1) beside the busy processes: sasgen's rule (``threads`` unset: the CPUs the other
processes leave free at the start, the search process on one thread), all the job's CPUs
(``threads=N``), the earlier rule (torch's pool at the job's CPUs:
``surrogate.inference.num_threads``) and ``threads=1``, and checks that the first and the last
give the same archive.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def _spin(stop) -> None:
    x = 0
    while not stop.is_set():
        x += 1


def _runs(load: int) -> None:
    """Whole short DSAS runs beside ``load`` busy processes (``--run``)."""
    import pandas as pd
    from support import compose_config

    from sasgen.run import run
    from sasgen.threads import available_cpus

    cpus = available_cpus()
    base = ["experiment=fast", "algo=dsas", "domain=teleop", "budget=400", "seed=1",
            "progress=false", "tracking.enabled=false", "checkpoint=false"]
    variants = {"sasgen rule (threads unset: the CPUs the load leaves free)": [],
                f"all CPUs (threads={cpus}, search on 1)": [f"threads={cpus}"],
                f"earlier rule (torch pool {cpus})": [f"threads={cpus}",
                                                      f"surrogate.inference.num_threads={cpus}"],
                "threads=1": ["threads=1"]}
    stop = mp.Event()
    procs = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(load)]
    for p in procs:
        p.start()
    seconds, archives = {}, {}
    try:
        import tempfile

        # An untimed warm-up run first: the first run of a process pays the imports, the
        # simulator's start and the allocator's first growth, which would count against
        # whichever variant came first.
        with tempfile.TemporaryDirectory() as tmp:
            warm = [o for o in base if not o.startswith(("budget=", "seed="))]
            run(compose_config([*warm, "budget=120", "seed=2", "threads=1"]),
                output_dir=Path(tmp) / "warm")
        for label, extra in variants.items():
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                result = run(compose_config(base + extra), output_dir=Path(tmp) / "run")
                seconds[label] = time.perf_counter() - t0
            df = pd.DataFrame(result.algorithm.final_archive.data(return_type="pandas"))
            archives[label] = df.sort_values("index").reset_index(drop=True)
    finally:
        stop.set()
        for p in procs:
            p.join(timeout=5)
    print(f"{cpus} CPUs, {load} busy process(es) beside the run; DSAS teleop experiment=fast, "
          "400 evaluations")
    one = seconds["threads=1"]
    for label, s in seconds.items():
        print(f"  {label:40s} {s:7.1f} s  ({s / one:.2f}x the threads=1 time)")
    first, last = list(archives)[0], "threads=1"
    same = archives[first].equals(archives[last])
    print(f"  same archive, {first} and threads=1: {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--load", type=int, default=1, help="busy processes beside the scorer")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--calls", type=int, default=20)
    ap.add_argument("--run", action="store_true", help="time whole short DSAS runs instead")
    args = ap.parse_args()
    if args.run:
        _runs(args.load)
        return

    import torch
    from support import compose_config

    from sasgen.algorithms.registry import algorithm_class
    from sasgen.domains import build_domain
    from sasgen.surrogates import SurrogateScorer
    from sasgen.threads import available_cpus, job_threads

    default = torch.get_num_threads()
    cfg = compose_config(["algo=sas", "domain=teleop", "device=cpu"])
    domain = build_domain(cfg.domain)
    search = algorithm_class(cfg.algo)(domain=domain, algo_cfg=cfg.algo, surrogate_cfg=cfg.surrogate,
                                     budget=10_000, seed=0)
    scorer = SurrogateScorer(search.model, domain)
    x = domain.sample_uniform(np.random.default_rng(0), 296)
    # sasgen's pick for a job beside --load others on this machine: its share of the CPUs
    share = max(1, available_cpus() // (1 + args.load))
    picked, _ = job_threads(None, launcher={"_target_": "JoblibLauncher", "n_jobs": 1 + args.load})
    variants = {"1 thread": 1, f"torch default ({default})": default,
                f"sasgen job share ({picked})": picked}
    stop = mp.Event()
    procs = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(args.load)]
    for p in procs:
        p.start()
    times: dict[str, list[float]] = {k: [] for k in variants}
    try:
        for n in variants.values():
            torch.set_num_threads(n)
            scorer.score(x)
        for _ in range(args.rounds):
            for label, n in variants.items():
                torch.set_num_threads(n)
                t0 = time.perf_counter()
                for _ in range(args.calls):
                    scorer.score(x)
                times[label].append((time.perf_counter() - t0) / args.calls)
    finally:
        stop.set()
        for p in procs:
            p.join(timeout=5)
    print(f"{available_cpus()} CPUs, {args.load} busy process(es) beside the scorer "
          f"(share {share}); score(296), {args.rounds} rounds x {args.calls} calls")
    base = min(times["1 thread"])
    for label, ts in times.items():
        print(f"  {label:28s} best {1e3 * min(ts):7.2f} ms  median {1e3 * statistics.median(ts):7.2f}"
              f" ms  ({min(ts) / base:.2f}x the 1-thread time)")


if __name__ == "__main__":
    main()
