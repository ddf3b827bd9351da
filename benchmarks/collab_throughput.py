"""Collaboration evaluation throughput on one core, its time split, and the MIQP repair time.

Usage::

    python benchmarks/collab_throughput.py [--n 40] [--measures dist_gp|path_overlap]
        [--human] [--sample uniform|cma] [--schedule bounded|every_tick] [--seed 0]

Pins the process to one CPU core and BLAS to one thread, then

1. evaluates ``--n`` scenarios (``uniform``: :meth:`CollabDomain.sample_uniform`; ``cma``: the
   CMA-MAE start distribution x0 = 0, σ = 1, every scenario needs a real MIQP repair) and
   prints scenarios per second (wall and CPU), ticks per episode and µs per tick;
2. re-runs a subset with timers and prints the CPU-time split: MIQP repair and MDP value
   iteration (CPU time of each call), and, inside the episode, kinematics (FK, Jacobian,
   twist → q̇), policy (belief, goal-to-go mapping, twist, state machines, bookkeeping, the
   hand's motion), human (MDP policy, arbitration) and self collision, measured by wrapping the
   episode's steps and the arm's methods from here (:class:`SplitTimer`: exclusive times, so a
   step's time excludes the kinematics it calls; calls preempted by other load are left out),
   and the rest of the process's CPU time;
3. times ``--repairs`` MIQP repairs of CMA-style random goal sets (the one-time SCIP
   initialisation of the first solve excluded) and prints the median and percentiles.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import functools  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterator  # noqa: E402

import numpy as np  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support import domain_values  # noqa: E402

from sasgen.domains import domain_settings  # noqa: E402
from sasgen.domains.collab import CollabDomain  # noqa: E402
from sasgen.domains.collab import episode as episode_mod  # noqa: E402
from sasgen.domains.collab.collision import SelfCollisionMonitor  # noqa: E402
from sasgen.domains.collab.mdp import HumanMDP  # noqa: E402
from sasgen.domains.robot.kinematics import MicoArm  # noqa: E402
from sasgen.domains.workspace import placement_regions  # noqa: E402
from sasgen.repair import MIQPRepair  # noqa: E402

# Paper settings (conf/domain/collab1.yaml, collab2.yaml, collab1_human.yaml).
COLLAB1_VALUES = domain_values("collab1")


def build(*, measures: str, human: bool, schedule: str) -> CollabDomain:
    values = OmegaConf.create(COLLAB1_VALUES)
    values.measures = measures
    values.collision_schedule = schedule
    if measures == "path_overlap":
        values.final_archive = {"dims": [20, 50], "ranges": [[1.0, 5.0], [0.0, 5.0]]}
        values.search_archive.dims = [20, 50, 2, 2, 2]
        values.search_archive.ranges = [[1.0, 5.0], [0.0, 5.0]] + [[-0.16, 0.16]] * 3
        values.downsample_dims = [10, 25, 1, 1, 1]
    if human:
        values.x0 = [0.0] * 9 + [3.0, 1.0]
        values.map_elites.x0 = [0.0, 0.6, 0.05] * 3 + [3.0, 1.0]
        values.human_search = True
    return CollabDomain(cfg=domain_settings(values))


def solutions(domain: CollabDomain, sample: str, n: int, rng: np.random.Generator) -> np.ndarray:
    if sample == "uniform":
        return domain.sample_uniform(rng, n)
    sols = domain.x0 + domain.sigma0 * rng.normal(size=(n, domain.solution_dim))
    if domain.human_search:
        sols[:, 9:] = domain.x0[9:] + 0.3 * rng.normal(size=(n, 2))
    return sols


class SplitTimer:
    """Exclusive wall time of wrapped callables, by part: time spent in a wrapped callee is
    charged to the callee's part only (a stack of running timers).

    A call whose exclusive time exceeds :attr:`PREEMPTED_S` is not counted (:attr:`dropped`):
    no step of a tick takes that long, so the process was descheduled in it (other load on the
    machine). On a loaded machine those few calls would otherwise dominate the sums; CPU-time
    clocks cost a system call each (~3 µs here), too much for ~10 µs steps.
    """

    #: Longer exclusive times are preemptions, not work (the bounded solve takes ~0.1 ms).
    PREEMPTED_S = 0.5e-3

    #: (owner, attribute, part): the episode's steps and the arm / monitor methods they call.
    TARGETS = [
        (episode_mod, "_human_step", "human"),
        (episode_mod, "_robot_step", "policy"),
        (episode_mod, "_end_of_tick", "policy"),
        (episode_mod, "_execute", "policy"),  # replanning bookkeeping (the twist: kinematics)
        (MicoArm, "ee_pose", "kinematics"),
        (MicoArm, "execute_twist", "kinematics"),
        (SelfCollisionMonitor, "check", "self_collision"),
    ]
    #: The two long steps before the episode, timed in CPU time.
    CPU_TARGETS = [(MIQPRepair, "repair", "repair"), (HumanMDP, "__init__", "mdp")]

    def __init__(self) -> None:
        self.totals: dict[str, float] = {}
        self.dropped = 0
        self._stack: list[list[float]] = []  # [start, time of timed callees]

    def _wrap(self, fn, part: str):
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            self._stack.append([time.perf_counter(), 0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                start, inner = self._stack.pop()
                spent = time.perf_counter() - start
                if spent - inner < self.PREEMPTED_S:
                    self.totals[part] = self.totals.get(part, 0.0) + spent - inner
                else:
                    self.dropped += 1
                if self._stack:
                    self._stack[-1][1] += spent

        return timed

    def _wrap_cpu(self, fn, part: str):
        """CPU time of a long call outside the episode (its system call is negligible there)."""

        @functools.wraps(fn)
        def timed(*args, **kwargs):
            start = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.totals[part] = self.totals.get(part, 0.0) + time.process_time() - start

        return timed

    @contextlib.contextmanager
    def installed(self) -> Iterator[SplitTimer]:
        """Wraps the targets for the duration of the block, then restores them."""
        targets = [(o, n, p, self._wrap) for o, n, p in self.TARGETS]
        targets += [(o, n, p, self._wrap_cpu) for o, n, p in self.CPU_TARGETS]
        saved = [(owner, name, owner.__dict__[name]) for owner, name, _, _ in targets]
        try:
            for (owner, name, part, wrap), (_, _, fn) in zip(targets, saved):
                setattr(owner, name, wrap(fn, part))
            yield self
        finally:
            for owner, name, fn in saved:
                setattr(owner, name, fn)


def pin_one_core() -> str:
    try:
        core = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        return f"pinned to core {core}"
    except (AttributeError, OSError):
        return "not pinned (no sched_setaffinity)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=40, help="scenarios in the throughput pass")
    parser.add_argument("--profile-n", type=int, default=20, help="scenarios in the split pass")
    parser.add_argument("--repairs", type=int, default=300, help="MIQP repairs to time")
    parser.add_argument("--measures", default="dist_gp", choices=["dist_gp", "path_overlap"])
    parser.add_argument("--human", action="store_true", help="human-policy-search variant")
    parser.add_argument("--sample", default="uniform", choices=["uniform", "cma"])
    parser.add_argument("--schedule", default="bounded", choices=["bounded", "every_tick"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    print(f"collab throughput: {pin_one_core()}, BLAS threads 1")
    domain = build(measures=args.measures, human=args.human, schedule=args.schedule)
    rng = np.random.default_rng(args.seed)
    warm = domain.evaluate(solutions(domain, args.sample, 1, rng)[0], seed=0)  # SCIP init, URDF
    del warm

    # 1. Throughput.
    sols = solutions(domain, args.sample, args.n, rng)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    results = [domain.evaluate(s, seed=i) for i, s in enumerate(sols)]
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    ok = [r for r in results if r.ok]
    ticks = sum(r.info["ticks"] for r in ok)
    print(
        f"\n[1] {args.n} scenarios ({args.sample}, {args.measures}"
        f"{', human search' if args.human else ''}, collision schedule {args.schedule})"
    )
    print(f"    {args.n / wall:6.2f} scenarios/s wall   {args.n / cpu:6.2f} scenarios/s CPU")
    print(
        f"    failed {len(results) - len(ok)}  "
        f"({sorted({r.reason.split(':')[0] for r in results if not r.ok})})"
    )
    if ok:
        print(
            f"    mean ticks {ticks / len(ok):.0f}   {1e6 * cpu / max(ticks, 1):.1f} µs CPU per "
            f"tick   mean T {np.mean([r.objective for r in ok]):.1f} s   replans/episode "
            f"{np.mean([r.info['replans'] for r in ok]):.2f}"
        )
        q = sum(r.info.get("collision_pair_queries", 0) for r in ok)
        c = sum(r.info.get("collision_checks", 0) for r in ok)
        print(
            f"    self-collision: {c / len(ok):.0f} checks/episode, {q / max(c, 1):.2f} pair "
            "queries per check (14 pairs)"
        )

    # 2. Time split.
    sub = sols[: args.profile_n]
    with SplitTimer().installed() as split:
        cpu0 = time.process_time()
        for i, s in enumerate(sub):
            domain.evaluate(s, seed=i)
        total = time.process_time() - cpu0
    timers = split.totals
    print(
        f"\n[2] time split over {len(sub)} scenarios (CPU ms per scenario, timers included; "
        f"{split.dropped} preempted calls not counted)"
    )
    parts = ["repair", "mdp", "kinematics", "policy", "human", "self_collision"]
    labels = {
        "repair": "MIQP repair",
        "mdp": "MDP value iteration",
        "kinematics": "kinematics (FK, Jacobian, q̇)",
        "policy": "policy + state machines",
        "human": "human policy + arbitration",
        "self_collision": "self collision",
    }
    accounted = 0.0
    for key in parts:
        v = timers.get(key, 0.0)
        accounted += v
        print(f"    {labels[key]:32s} {1e3 * v / len(sub):7.1f} ms  {100 * v / total:5.1f} %")
    rest = total - accounted
    print(
        f"    {'rest (loop, occupancy, result)':32s} {1e3 * rest / len(sub):7.1f} ms  "
        f"{100 * rest / total:5.1f} %"
    )
    print(f"    {'total':32s} {1e3 * total / len(sub):7.1f} ms")

    # 3. MIQP repair time.
    rep = MIQPRepair(regions=placement_regions())
    rep.repair(np.zeros((3, 2)))  # one-time SCIP initialisation
    goal_sets = [rng.normal(size=(3, 2)) for _ in range(args.repairs)]
    times, cpu_times, statuses = [], [], {}
    for g in goal_sets:
        c0 = time.process_time()
        r = rep.repair(g)
        cpu_times.append(time.process_time() - c0)
        times.append(r.solve_time_s)
        statuses[r.status] = statuses.get(r.status, 0) + 1
    t, c = 1e3 * np.array(times), 1e3 * np.array(cpu_times)
    print(f"\n[3] MIQP repair of {args.repairs} CMA-style goal sets (x0 = 0, σ = 1), {statuses}")
    print(
        f"    wall median {np.median(t):.2f} ms, p90 {np.percentile(t, 90):.2f} ms, max {t.max():.2f} ms"
    )
    print(
        f"    CPU  median {np.median(c):.2f} ms, p90 {np.percentile(c, 90):.2f} ms, max {c.max():.2f} ms"
    )
    if hasattr(os, "getloadavg"):
        print(
            f"\nload average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (wall-clock "
            "figures suffer when it exceeds the CPU count; CPU-time figures much less)"
        )


if __name__ == "__main__":
    main()
