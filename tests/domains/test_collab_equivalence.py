"""Faster collaboration code changes no outcome: 36 scenarios reproduce their recorded results.

The recording (``data/collab_equivalence.json``) was made by the code before the throughput
work of issue 28 item 5 (the tick loop, kinematics, self collision and repair speed-ups). Every
scenario must give the same results bit for bit: objective, search objective, measures,
regularisation cost and repaired scenario as exact floats (``float.hex``), the episode counters,
and the SHA-256 of every recorded trajectory and of the occupancy grids (any rounding change
in any tick changes a digest). The set covers Collaboration I (``dist_gp``) and II
(``path_overlap``), the human-search variant (stochastic human, its own seeds), uniform and
CMA-style solutions (real MIQP repairs, some of which fail) and both collision schedules.

Re-record (only from code known to be equivalent)::

    python tests/domains/test_collab_equivalence.py --record
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

if __name__ == "__main__":  # the recorder: make ``support`` / ``collab_fixtures`` importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

from collab_fixtures import COLLAB2_OVERRIDES, HUMAN_OVERRIDES, make_domain  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "collab_equivalence.json"

#: Variant name → (domain overrides, solution draws). A draw is (kind, count, rng seed):
#: ``uniform`` = :meth:`CollabDomain.sample_uniform`, ``cma`` = x0 + N(0, 1) (CMA-MAE's start).
#: Every variant runs under the paper's config, repair limits included: the repair's work limit
#: is a node count (``domain.repair.node_limit``), so a loaded machine gets the same goals
#: (`docs/deviations.md` §15). The recording was made with the time limit out of reach.
VARIANTS: dict[str, tuple[list[dict[str, Any]], list[tuple[str, int, int]]]] = {
    "collab1": ([], [("uniform", 10, 11), ("cma", 4, 12)]),
    "collab1_every_tick": ([{"collision_schedule": "every_tick"}], [("uniform", 3, 13)]),
    "collab2": ([COLLAB2_OVERRIDES], [("uniform", 7, 21), ("cma", 2, 22)]),
    "collab1_human": ([HUMAN_OVERRIDES], [("uniform", 8, 31), ("cma", 2, 32)]),
}

_INFO_KEYS = ("ticks", "timed_out", "replans_joint_limit", "replans_self_collision",
              "robot_goal_order", "bounded_solves", "collision_checks", "collision_pair_queries",
              "vi_iterations", "goal_regions", "repair_status")
_FLOAT_INFO_KEYS = ("time", "human_wait_time", "robot_wait_time", "max_wrong_goal_prob",
                    "robot_path_length", "human_path_length", "min_goal_distance", "repair_cost")


def _solutions(domain: Any, kind: str, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return domain.sample_uniform(rng, n)
    sols = domain.x0 + domain.sigma0 * rng.normal(size=(n, domain.solution_dim))
    if domain.human_search:
        sols[:, 9:] = domain.x0[9:] + 0.3 * rng.normal(size=(n, 2))
    return sols


def _digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    head = f"{a.dtype.str}{a.shape}".encode()
    return hashlib.sha256(head + a.tobytes()).hexdigest()


def _hex(values: Any) -> list[str]:
    return [float(v).hex() for v in np.asarray(values, dtype=np.float64).ravel()]


def summarise(result: Any) -> dict[str, Any]:
    """The exact, JSON-able record of one scenario result."""
    out: dict[str, Any] = {"ok": bool(result.ok), "reason": result.reason,
                           "scenario": _hex(result.scenario)}
    if not result.ok:
        return out
    info = result.info
    out.update(
        objective=float(result.objective).hex(),
        search_objective=float(result.search_objective).hex(),
        measures=_hex(result.measures),
        search_measures=_hex(result.search_measures),
        reg_cost=float(result.reg_cost).hex(),
        occupancy=_digest(result.occupancy),
        info={k: info[k] for k in _INFO_KEYS},
        float_info={k: float(info[k]).hex() for k in _FLOAT_INFO_KEYS},
        trajectories={k: _digest(v) for k, v in sorted(result.trajectories.items())},
    )
    return out


def cases() -> list[tuple[str, int, int]]:
    """``(variant, draw index, solution index)`` of every recorded scenario."""
    return [(name, d, i) for name, (_, draws) in VARIANTS.items()
            for d, (_, n, _) in enumerate(draws) for i in range(n)]


def run_variant(name: str) -> dict[str, dict[str, Any]]:
    """Evaluates every scenario of one variant: ``"draw/index"`` → its summary."""
    overrides, draws = VARIANTS[name]
    domain = make_domain(*overrides)
    out = {}
    for d, (kind, n, seed) in enumerate(draws):
        for i, sol in enumerate(_solutions(domain, kind, n, seed)):
            result = domain.evaluate(sol, seed=100 * d + i, record=True)
            out[f"{d}/{i}"] = summarise(result)
    return out


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    return json.loads(DATA.read_text())


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_same_outcomes_bit_for_bit(variant: str, recorded: dict[str, Any]) -> None:
    now = run_variant(variant)
    then = recorded[variant]
    assert sorted(now) == sorted(then)
    for key in then:
        assert now[key] == then[key], f"{variant} scenario {key} differs from the recording"
    # The draws exercise what the optimisations touch: repairs that fail, replanning,
    # bounded twist solves and self-collision queries.
    ok = [v for v in then.values() if v["ok"]]
    assert ok and all(v["info"]["bounded_solves"] > 0 for v in ok)


def test_recording_covers_the_paths(recorded: dict[str, Any]) -> None:
    everything = [v for variant in recorded.values() for v in variant.values()]
    assert len(everything) == len(cases()) >= 30
    ok = [v for v in everything if v["ok"]]
    assert any(v["info"]["replans_self_collision"] or v["info"]["replans_joint_limit"]
               for v in ok)
    statuses = {v["info"]["repair_status"] for v in ok}
    assert {"valid_input", "optimal"} <= statuses  # inputs kept as they are and real MIQP solves


def main() -> None:
    if "--record" not in sys.argv:
        sys.exit("usage: python tests/domains/test_collab_equivalence.py --record")
    data = {name: run_variant(name) for name in VARIANTS}
    DATA.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    n_ok = sum(v["ok"] for variant in data.values() for v in variant.values())
    print(f"recorded {sum(len(v) for v in data.values())} scenarios ({n_ok} ok) to {DATA}")


if __name__ == "__main__":
    main()
