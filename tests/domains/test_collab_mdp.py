"""Tests of the soft-MDP human model (`docs/domains.md` §4.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import logsumexp

from sasgen.domains.base import ScenarioError
from sasgen.domains.collab.mdp import (
    ACTIONS,
    DIAGONAL,
    GOAL,
    HUMAN,
    OBSTACLE,
    HumanMDP,
    MDPParams,
)

GOALS = np.array([[0.6, 0.05], [0.55, 0.15], [0.2, 0.6]])
START = (0.91, 0.05)


@pytest.fixture(scope="module")
def mdp() -> HumanMDP:
    return HumanMDP(goals=GOALS)


def _reference_soft_vi(mdp: HumanMDP, gi: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Loop-by-loop soft value iteration, transcribed from §4.4 (no vectorisation)."""
    nx, ny = mdp.dims
    types, p, T = mdp.cell_types[gi], mdp.params, mdp.inverse_temperature
    V = np.zeros((nx, ny))
    for k in range(1, p.vi_max_iters + 1):
        Q = np.zeros((nx, ny, 8))
        for i in range(nx):
            for j in range(ny):
                for a, (di, dj) in enumerate(ACTIONS):
                    ni, nj = i + di, j + dj
                    if not (0 <= ni < nx and 0 <= nj < ny):
                        r = -1.0 if types[i, j] == OBSTACLE else -0.01
                        ni, nj = i, j
                    elif types[ni, nj] == OBSTACLE:
                        r = -1.0
                    else:
                        r = -0.01 * math.sqrt(2.0) if DIAGONAL[a] else -0.01
                    Q[i, j, a] = r + p.discount * V[ni, nj]
        Vn = (logsumexp(T * Q, axis=2) - math.log(8)) / T
        goal = types == GOAL
        Vn[goal] = 1.0
        delta = np.abs(Vn - V)[~goal].mean()
        V = Vn
        if delta < p.vi_mean_delta:
            return V, Q, k
    raise AssertionError("reference VI did not converge")


def test_grid_dims_are_the_float_floor(mdp: HumanMDP) -> None:
    assert mdp.dims.tolist() == [37, 42]


def test_coordinate_maps_match_spec_examples(mdp: HumanMDP) -> None:
    assert mdp.real_to_grid((0.91, 0.05)) == (15, 3)
    np.testing.assert_allclose(mdp.center_of_cell((15, 3)), [0.875, 0.025])
    np.testing.assert_allclose(mdp.center_of_cell((0, 0)), [0.125, -0.125])
    # Effective cell width 1.9/37 and 2.15/42 in real_to_grid, 0.05 in center_of_cell.
    assert mdp.real_to_grid((0.1 + 1.9 / 37 * 10 + 1e-4, -0.15 + 2.15 / 42 * 7 + 1e-4)) == (10, 7)
    # The maps agree only up to x-index 18 and y-index 21 (§4.4).
    for ix in range(19):
        for iy in range(22):
            assert mdp.real_to_grid(mdp.center_of_cell((ix, iy))) == (ix, iy)
    assert mdp.real_to_grid(mdp.center_of_cell((30, 3)))[0] != 30
    assert mdp.real_to_grid(mdp.center_of_cell((3, 30)))[1] != 30


def test_cell_types(mdp: HumanMDP) -> None:
    types = mdp.cell_types
    assert types.shape == (3, 37, 42)
    assert types[0][15, 3] == HUMAN  # start cell
    # Robot quadrant (centre x ≤ 0.409 and y ≤ 0.338) and the base disc are obstacles.
    assert types[0][mdp.real_to_grid((0.2, 0.0))] == OBSTACLE
    assert types[0][6, 9] == OBSTACLE  # centre (0.425, 0.325), 2.1 cm from the base
    assert types[0][6, 10] == OBSTACLE  # centre (0.425, 0.375), 4.0 cm from the base
    assert types[0][5, 10] != OBSTACLE  # centre (0.375, 0.375), 5.02 cm: outside the disc
    assert types[0][7, 9] != OBSTACLE
    # One grid per goal: own goal GOAL, other goals OBSTACLE.
    for gi in range(3):
        for j, c in enumerate(mdp.goal_cells):
            assert types[gi][tuple(c)] == (GOAL if j == gi else OBSTACLE)


def test_value_iteration_converges_and_matches_reference(mdp: HumanMDP) -> None:
    assert np.all(mdp.iterations > 0) and np.all(mdp.iterations < 5000)
    for gi in (1,):  # the loop reference is slow (~2 s per goal); one goal suffices
        V, Q, k = _reference_soft_vi(mdp, gi)
        assert k == mdp.iterations[gi]
        np.testing.assert_allclose(mdp.values[gi], V, atol=1e-12)
        np.testing.assert_allclose(mdp.q_values[gi], Q, atol=1e-12)
        np.testing.assert_array_equal(mdp.best_action[gi], np.argmax(Q, axis=2))
    for gi in range(3):
        assert mdp.values[gi][tuple(mdp.goal_cells[gi])] == 1.0


def test_greedy_path_reaches_every_goal(mdp: HumanMDP) -> None:
    for gi in range(3):
        path = mdp.greedy_path(START, gi, max_steps=200)
        np.testing.assert_allclose(path[-1], GOALS[gi])
        # Cell-to-cell steps of at most one cell in each axis, never through an obstacle.
        cells = [mdp.real_to_grid(p) for p in path[1:-1]]
        assert all(mdp.cell_types[gi][c] != OBSTACLE for c in cells)
        assert len(path) < 40


def test_next_location_steers_to_neighbour_centres(mdp: HumanMDP) -> None:
    nxt = mdp.next_location(START, 0)
    c = np.array(mdp.real_to_grid(START))
    c2 = np.array(mdp.real_to_grid(nxt))
    assert np.max(np.abs(c2 - c)) == 1
    np.testing.assert_allclose(nxt, mdp.center_of_cell(c2))
    # In the goal cell the policy returns the goal position itself.
    np.testing.assert_allclose(mdp.next_location(GOALS[1] + 0.001, 1), GOALS[1])


SHARED = np.array([[0.6, 0.05], [0.605, 0.03], [0.2, 0.6]])


def test_two_goals_in_one_cell_raise_scenario_error_under_the_reference_rule(mdp: HumanMDP) -> None:
    assert mdp.real_to_grid(SHARED[0]) == mdp.real_to_grid(SHARED[1])  # premise: one cell
    with pytest.raises(ScenarioError, match="no goal cell"):
        HumanMDP(goals=SHARED, shared_goal_cell="error")


def test_two_goals_in_one_cell_keep_each_grids_own_goal_cell() -> None:
    """The fix (surprise 16): each grid's goal cell is its own goal's; the others' cells are
    obstacles exactly as in the reference, and the values are the reference VI's."""
    shared = HumanMDP(goals=SHARED)
    cell = shared.real_to_grid(SHARED[0])
    for gi in range(3):
        assert int(np.sum(shared.cell_types[gi] == GOAL)) == 1
    assert shared.cell_types[0][cell] == GOAL and shared.cell_types[1][cell] == GOAL
    assert shared.cell_types[2][cell] == OBSTACLE
    for gi in (0, 1):
        values, _, iters = _reference_soft_vi(shared, gi)
        np.testing.assert_allclose(shared.values[gi], values, atol=1e-12)
        assert shared.iterations[gi] == iters
    # Both goals are reachable: the policy walks from the start into their common cell and
    # then returns each goal's own position.
    np.testing.assert_allclose(shared.next_location(SHARED[0] + 0.001, 0), SHARED[0])
    np.testing.assert_allclose(shared.next_location(SHARED[0] + 0.001, 1), SHARED[1])


def test_goals_in_distinct_cells_give_the_same_grids_under_both_rules(mdp: HumanMDP) -> None:
    reference = HumanMDP(goals=GOALS, shared_goal_cell="error")
    np.testing.assert_array_equal(mdp.cell_types, reference.cell_types)
    np.testing.assert_array_equal(mdp.values, reference.values)


def test_unknown_shared_goal_cell_rule_is_refused() -> None:
    with pytest.raises(ValueError, match="shared_goal_cell must be one of own_goal, error"):
        HumanMDP(goals=GOALS, shared_goal_cell="later_wins")


def test_non_convergence_raises_scenario_error() -> None:
    with pytest.raises(ScenarioError, match="did not converge"):
        HumanMDP(goals=GOALS, params=MDPParams(vi_max_iters=5))


def test_stochastic_sampling_is_seeded(mdp: HumanMDP) -> None:
    soft = HumanMDP(goals=GOALS, inverse_temperature=10**2.5)
    c = soft.real_to_grid(START)
    probs = soft.action_probabilities(0, c)
    assert probs.sum() == pytest.approx(1.0) and np.all(probs > 0)
    assert np.argmax(probs) == soft.best_action[0][c]

    def run(seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        return np.array([soft.next_location(START, 0, rng) for _ in range(200)])

    np.testing.assert_array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))
    # Empirical frequencies follow softmax(T·Q).
    rng = np.random.default_rng(0)
    counts = np.bincount([soft._sample_action(0, c, rng) for _ in range(20000)], minlength=8)
    np.testing.assert_allclose(counts / counts.sum(), probs, atol=0.015)
