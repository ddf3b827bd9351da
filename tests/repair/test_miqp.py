"""Tests of the MIQP scenario repair (paper App. C, `docs/domains.md` §4.2)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from sasgen.domains.workspace import placement_regions
from sasgen.repair import (
    DEFAULT_HALF_SIZE,
    DEFAULT_NODE_LIMIT,
    DEFAULT_SAFETY_TIME_LIMIT_S,
    MIQPRepair,
    Rect,
    RegionSet,
    check_configuration,
    repair_by_enumeration,
)

REGIONS = placement_regions()


@pytest.fixture(scope="module")
def repairer() -> MIQPRepair:
    return MIQPRepair(regions=REGIONS)


def _random_inputs(seed: int, n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    wide = [rng.uniform(-0.2, 0.9, size=(3, 2)) for _ in range(n)]
    cma = [rng.normal(0.0, 1.0, size=(3, 2)) for _ in range(n // 2)]
    near = [np.array([0.6, 0.05]) + rng.normal(0.0, 0.1, size=(3, 2)) for _ in range(n // 2)]
    return wide + cma + near


@pytest.mark.parametrize("skip_valid", [True, False])
def test_valid_goals_stay_in_place(skip_valid: bool) -> None:
    rep = MIQPRepair(regions=REGIONS, skip_valid=skip_valid)
    goals = np.array([[0.55, 0.0], [0.65, 0.1], [0.2, 0.6]])
    res = rep.repair(goals)
    assert res.ok and res.reason == ""
    assert res.cost == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(res.positions, goals, atol=1e-9)
    assert res.regions.tolist() == [0, 0, 1]
    assert res.status == ("valid_input" if skip_valid else "optimal")


def test_overlapping_goals_are_separated(repairer: MIQPRepair) -> None:
    goals = np.array([[0.6, 0.05], [0.6, 0.05], [0.61, 0.06]])
    res = repairer.repair(goals)
    assert res.ok and res.status == "optimal"
    valid, why = check_configuration(res.positions, regions=REGIONS)
    assert valid, why
    assert res.cost > 0.0
    cheb = [
        np.max(np.abs(res.positions[i] - res.positions[j])) for i, j in [(0, 1), (0, 2), (1, 2)]
    ]
    assert min(cheb) >= 2 * DEFAULT_HALF_SIZE - 1e-9


def test_out_of_region_goals_move_into_regions(repairer: MIQPRepair) -> None:
    goals = np.array([[0.0, 0.0], [0.9, 0.9], [0.41, 0.34]])
    res = repairer.repair(goals)
    assert res.ok
    valid, why = check_configuration(res.positions, regions=REGIONS)
    assert valid, why
    assert set(res.regions.tolist()) <= {0, 1}


def test_matches_exhaustive_enumeration(repairer: MIQPRepair) -> None:
    """SCIP's optimum equals the 512-assignment enumeration of `docs/domains.md` §4.2."""
    for goals in _random_inputs(seed=3, n=16):
        res = repairer.repair(goals)
        ref, ref_cost = repair_by_enumeration(goals, regions=REGIONS)
        assert res.ok and ref is not None
        assert res.cost == pytest.approx(ref_cost, abs=1e-9)
        valid, why = check_configuration(res.positions, regions=REGIONS)
        assert valid, why


def test_cost_is_sum_of_squared_displacements(repairer: MIQPRepair) -> None:
    for goals in _random_inputs(seed=4, n=6):
        res = repairer.repair(goals)
        assert res.cost == pytest.approx(float(np.sum((res.positions - goals) ** 2)), abs=1e-15)
        assert res.solver_objective == pytest.approx(res.cost, abs=1e-5)


def test_paper_formulation_has_the_same_optimum(repairer: MIQPRepair) -> None:
    paper = MIQPRepair(regions=REGIONS, formulation="paper", reuse_models=False)
    for goals in _random_inputs(seed=5, n=4):
        assert paper.repair(goals).cost == pytest.approx(repairer.repair(goals).cost, abs=1e-9)


def test_infeasible_region_too_small() -> None:
    tiny = RegionSet.of([Rect(xmin=0.0, xmax=0.01, ymin=0.0, ymax=0.01), Rect(0.5, 0.7, 0.5, 0.7)])
    rep = MIQPRepair(regions=tiny)
    allowed = np.array([[True, False], [True, False]])  # both objects only in the tiny region
    res = rep.repair(np.array([[0.0, 0.0], [0.01, 0.01]]), allowed=allowed)
    assert not res.ok
    assert res.status == "infeasible"
    assert "infeasible" in res.reason
    assert np.isnan(res.cost) and res.regions.tolist() == [-1, -1]
    # With the second region allowed for one object the same input is repairable.
    ok = rep.repair(np.array([[0.0, 0.0], [0.01, 0.01]]), allowed=np.array([[1, 0], [1, 1]]))
    assert ok.ok and ok.regions.tolist() == [0, 1]


def test_object_without_allowed_region_fails_cleanly(repairer: MIQPRepair) -> None:
    res = repairer.repair(np.zeros((2, 2)), allowed=np.array([[True, True], [False, False]]))
    assert not res.ok and "no allowed region" in res.reason
    res = repairer.repair(np.array([[np.nan, 0.0]]))
    assert not res.ok and res.status == "invalid_input"


def test_region_outside_global_bounds_fails_cleanly() -> None:
    rep = MIQPRepair(regions=RegionSet.of([Rect(2.0, 3.0, 2.0, 3.0)]))
    res = rep.repair(np.array([[2.5, 2.5]]))
    assert not res.ok and "bounds" in res.reason


def test_per_object_mask_is_respected(repairer: MIQPRepair) -> None:
    goals = np.array([[0.6, 0.05], [0.6, 0.05], [0.6, 0.05]])
    allowed = np.array([[True, False], [False, True], [False, True]])
    res = repairer.repair(goals, allowed=allowed)
    assert res.ok and res.regions.tolist() == [0, 1, 1]
    valid, why = check_configuration(res.positions, regions=REGIONS, allowed=allowed)
    assert valid, why


def test_deterministic_and_history_independent() -> None:
    inputs = _random_inputs(seed=6, n=8)
    a = MIQPRepair(regions=REGIONS)
    first = [a.repair(g).positions for g in inputs]
    again = [a.repair(g).positions for g in inputs]
    b = MIQPRepair(regions=REGIONS, reuse_models=False)
    reverse = [b.repair(g).positions for g in inputs[::-1]][::-1]
    for x, y, z in zip(first, again, reverse):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x, z)
    # Symmetric optimum (identical raw points, the CMA x0): the tie is broken the same way.
    # The cached model (``a``, after many solves) must break it like a fresh one.
    tied = [np.zeros((3, 2)), np.full((3, 2), 0.4), np.tile([0.6, 0.05], (3, 1))]
    for g in tied:
        fresh = MIQPRepair(regions=REGIONS).repair(g).positions
        np.testing.assert_array_equal(a.repair(g).positions, fresh)
        np.testing.assert_array_equal(a.repair(g).positions, fresh)


def test_time_limit_without_solution_is_a_failure_not_an_exception() -> None:
    rep = MIQPRepair(regions=REGIONS, time_limit_s=1e-9)
    res = rep.repair(np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]))
    # Either SCIP solved it before checking the clock or it reports a clean failure.
    assert res.ok or (res.reason and res.status in {"timelimit", "infeasible", "error"}), res


def test_picklable(repairer: MIQPRepair) -> None:
    repairer.repair(np.zeros((3, 2)))
    clone = pickle.loads(pickle.dumps(repairer))
    np.testing.assert_array_equal(
        clone.repair(np.zeros((3, 2))).positions, repairer.repair(np.zeros((3, 2))).positions
    )


def test_median_solve_time(repairer: MIQPRepair) -> None:
    repairer.repair(np.zeros((3, 2)))  # one-time SCIP initialisation
    times = [repairer.repair(g).solve_time_s for g in _random_inputs(seed=7, n=20)]
    assert np.median(times) < 0.05  # target 20 ms; loose bound for loaded CI machines


# ------------------------------------------------------------------ work limits (deviations §15)

#: Six goals crowded into the side table: 169 nodes to optimality (the collaboration's three
#: goals need at most ~40, docs/benchmarks.md §11), a feasible incumbent from node 80 on.
CROWDED = np.random.default_rng(6).normal(size=(6, 2)) * 0.05 + np.array([0.6, 0.0])


def test_node_limit_gives_the_same_incumbent_whatever_the_time_limit() -> None:
    """At the node limit the result is SCIP's incumbent after a fixed amount of work: the same
    with any wall-clock limit that is not hit, from a cached or a fresh model, repeated."""
    cached = MIQPRepair(regions=REGIONS, node_limit=100, time_limit_s=600.0)
    first = cached.repair(CROWDED)
    assert first.ok and first.status == "nodelimit" and first.node_limit_hit
    assert not first.time_limit_hit and first.nodes == 100
    optimum = MIQPRepair(regions=REGIONS, node_limit=None, time_limit_s=600.0).repair(CROWDED)
    assert optimum.status == "optimal" and not optimum.node_limit_hit
    assert optimum.nodes > 100 and first.cost > optimum.cost + 1e-4  # stopped early: suboptimal
    valid, why = check_configuration(first.positions, regions=REGIONS, tol=1e-6)
    assert valid, why
    others = [
        cached.repair(CROWDED),
        MIQPRepair(regions=REGIONS, node_limit=100, time_limit_s=1e6, reuse_models=False)
        .repair(CROWDED),
        cached.repair(CROWDED, time_limit_s=30.0),
    ]
    for other in others:
        np.testing.assert_array_equal(other.positions, first.positions)
        assert (other.status, other.nodes, other.cost) == (first.status, 100, first.cost)
        assert other.lp_iterations == first.lp_iterations
    info = first.as_info()
    assert info["repair_node_limit_hit"] is True and info["repair_time_limit_hit"] is False
    assert info["repair_nodes"] == 100


def test_node_limit_without_incumbent_is_a_failure() -> None:
    res = MIQPRepair(regions=REGIONS, node_limit=20).repair(CROWDED)
    assert not res.ok and res.status == "nodelimit" and "node limit 20" in res.reason
    assert not res.time_limit_hit and res.nodes == 20


def test_default_limits_leave_the_optimum() -> None:
    """The defaults (the paper config's) reach the optimum of every collaboration repair."""
    rep = MIQPRepair(regions=REGIONS)
    assert rep.node_limit == DEFAULT_NODE_LIMIT and rep.time_limit_s == DEFAULT_SAFETY_TIME_LIMIT_S
    for g in _random_inputs(seed=8, n=10):
        res = rep.repair(g)
        assert res.ok and res.status in {"optimal", "valid_input"}
        assert not res.node_limit_hit and not res.time_limit_hit


def test_safety_time_limit_hit_is_a_failure() -> None:
    """A hit of the wall-clock safety limit never returns a result, since where the clock
    stops the search depends on the load."""
    rep = MIQPRepair(regions=REGIONS, node_limit=None, time_limit_s=1e-9)
    res = rep.repair(CROWDED)
    assert not res.ok and res.status == "timelimit" and res.time_limit_hit
    assert "safety time limit" in res.reason and np.isnan(res.cost)
    np.testing.assert_array_equal(res.positions, CROWDED)
    assert res.as_info()["repair_time_limit_hit"] is True
    # The same instance (and its cached model) is still usable afterwards.
    again = rep.repair(CROWDED, time_limit_s=600.0)
    assert again.ok and again.status == "optimal"


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "10"])
def test_node_limit_must_be_a_positive_integer(bad) -> None:
    with pytest.raises((ValueError, TypeError), match="node_limit"):
        MIQPRepair(regions=REGIONS, node_limit=bad)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_time_limit_must_be_positive(bad) -> None:
    with pytest.raises(ValueError, match="time_limit_s"):
        MIQPRepair(regions=REGIONS, time_limit_s=bad)


def test_safety_time_limit_hit_with_an_incumbent_is_a_failure(monkeypatch) -> None:
    """Even with a feasible incumbent (the reference used it): SCIP's incumbent after 100 nodes
    reported as a time-limit stop must fail the repair."""
    original = MIQPRepair._solve

    def stopped_by_the_clock(self, model, p, time_limit_s, node_limit):
        status, *rest = original(self, model, p, time_limit_s, 100)
        assert status == "nodelimit" and rest[0] is not None  # an incumbent exists
        return ("timelimit", *rest)

    monkeypatch.setattr(MIQPRepair, "_solve", stopped_by_the_clock)
    res = MIQPRepair(regions=REGIONS).repair(CROWDED)
    assert not res.ok and res.status == "timelimit" and res.time_limit_hit
    assert "safety time limit" in res.reason and res.nodes == 100
    assert np.isfinite(res.solver_objective)
