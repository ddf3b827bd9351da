"""Tests of the shared workspace collaboration domain (`docs/domains.md` §4)."""

from __future__ import annotations

import itertools
import math
import pickle

import numpy as np
import pytest
import torch
from collab_fixtures import COLLAB2_OVERRIDES, HUMAN_OVERRIDES, collab_config, make_domain

from sasgen.domains import build_domain
from sasgen.domains.collab import HUMAN_START, CollabDomain, HumanState, RobotState
from sasgen.domains.collab import scenario as S
from sasgen.domains.robot.kinematics import DT
from sasgen.repair import MIQPRepair, Rect, RegionSet

#: Mechanics scenario (see test_mechanics_scenario): goals 0 and 1 on the side table, 20 cm
#: apart; goal 2 on the main table. Valid as given (no repair).
MECHANICS = np.array([0.0, 0.6, 0.15, 0.0, 0.6, -0.05, 0.0, 0.2, 0.7])
#: All goals on the side table near each other: the robot ends on goal 2 while the human
#: works on it and has to wait (0.675 s).
SAME_GOAL = np.array([0.0, 0.54, 0.094, 0.0, 0.624, 0.08, 0.0, 0.581, 0.179])
#: Goals 0 and 1 in one MDP cell (x cell [0.5622, 0.6135] of width 1.9/37) but 5.01 cm apart,
#: so the MIQP keeps them (`docs/domains.md` §6 item 16).
SAME_CELL = np.array([0.0, 0.5624, 0.05, 0.0, 0.6125, 0.05, 0.0, 0.2, 0.6])


@pytest.fixture(scope="module")
def collab1_domain() -> CollabDomain:
    return make_domain()


@pytest.fixture(scope="module")
def collab2_domain() -> CollabDomain:
    return make_domain(COLLAB2_OVERRIDES)


@pytest.fixture(scope="module")
def human_domain() -> CollabDomain:
    return make_domain(HUMAN_OVERRIDES)


@pytest.fixture(scope="module")
def mechanics_run(collab1_domain):
    return collab1_domain.evaluate(MECHANICS, seed=0, record=True)


@pytest.fixture(scope="module")
def same_goal_run(collab1_domain):
    return collab1_domain.evaluate(SAME_GOAL, seed=0, record=True)


def _runs(codes: np.ndarray, value: int) -> list[int]:
    return [len(list(g)) for k, g in itertools.groupby(codes.tolist()) if k == value]


# ------------------------------------------------------------------------------ construction


def test_construction_from_config(collab1_domain, collab2_domain) -> None:
    d = collab1_domain
    assert isinstance(d, CollabDomain)
    assert d.solution_dim == 9 and d.occupancy_channels == 2
    assert d.final_archive.dims == (27, 65) and d.search_archive.dims == (27, 65, 2, 2, 2)
    assert d.search_archive.learning_rate == 0.1 and d.search_archive.threshold_min == 0.0
    assert d.final_archive.learning_rate is None and d.final_archive.threshold_min == -math.inf
    assert d.measure_names == ("min_goal_distance", "max_wrong_goal_prob")
    assert collab2_domain.measure_names == ("robot_path_length", "total_wait_time")
    assert collab2_domain.downsample_dims == (10, 25, 1, 1, 1)
    # θ follows the settings: human search adds the two human parameters (App. G.2).
    human = make_domain({"human_search": True})
    assert human.solution_dim == 11 and human.theta_names[9:] == (
        "human inverse temperature (log10)", "human velocity coefficient")
    assert [p.used for p in d.theta] == [False, True, True] * 3
    # build_domain builds the class named by _target_.
    assert isinstance(build_domain(collab_config()), CollabDomain)


def test_picklable(collab1_domain) -> None:
    clone = pickle.loads(pickle.dumps(collab1_domain))
    assert clone.solution_dim == 9


# ------------------------------------------------------------------------------ mechanics


def test_mechanics_scenario(mechanics_run) -> None:
    """An outcome that follows from the mechanics of §4.5-§4.8.

    * The human visits the goals in the fixed order 0 → 1 → 2.
    * Every work phase lasts exactly its tick count: the permit tick plus 200 human ticks
      (201 recorded WORK ticks) and 120 + 1 robot ticks; the robot resets twice (121 ticks).
    * The robot's first goal is goal 1: initially b is uniform and F(0) = 1, F(1) = 0,
      F(2) = 1 (the side-table goals are the robot's closest, and goal 1 at y = −0.05 is
      closer to the start EE (0.283, −0.054) than goal 0), so the twist pulls 2/3 towards
      goal 1; as the human walks to goal 0 the belief concentrates on 0, F(0) = 1 dominates
      and the robot stops at goal 1 (it is accepted because F(argmax b) = 1).
    * Nobody waits: the human works on goal 0 while the robot works on goal 1.
    * The human walks at ≤ 0.125 m/s, so T ≥ Σ_k ‖start − g_k‖/0.125 + 3·201·dt.
    """
    r = mechanics_run
    assert r.ok, r.reason
    tr = r.trajectories
    assert r.reg_cost == 0.0 and r.info["repair_status"] == "valid_input"
    np.testing.assert_allclose(r.scenario, MECHANICS)
    # Fixed human order.
    changes = [int(g) for g, _ in itertools.groupby(tr["human_goal"].tolist())]
    assert changes == [0, 1, 2]
    # Exact state durations.
    assert _runs(tr["human_state"], HumanState.WORK) == [201, 201, 201]
    assert _runs(tr["robot_state"], RobotState.WORK) == [121, 121, 121]
    assert _runs(tr["robot_state"], RobotState.RESET) == [121, 121]
    assert all(n == 121 for n in _runs(tr["robot_state"], RobotState.REPLAN))
    # Goal-set policy outcome.
    assert r.info["robot_goal_order"][0] == 1
    assert sorted(r.info["robot_goal_order"]) == [0, 1, 2]
    assert r.info["total_wait_time"] == 0.0
    # Mutual exclusion: never both working on the same goal.
    both = (tr["human_state"] == HumanState.WORK) & (tr["robot_state"] == RobotState.WORK)
    assert not np.any(both & (tr["human_goal"] == tr["robot_goal"]))
    # Time: the tick both are done; bounded below by the human's walking and work.
    assert r.objective == pytest.approx(len(tr["t"]) * DT)
    goals = tr["goals"][:, :2]
    walk = sum(np.linalg.norm(goals[k] - np.array(HUMAN_START[:2])) for k in range(3))
    assert r.objective >= walk / 0.125 + 3 * 201 * DT
    assert r.objective < 100.0 and not r.info["timed_out"]


def test_recorded_trajectories(mechanics_run) -> None:
    tr = mechanics_run.trajectories
    n = len(tr["t"])
    assert tr["robot_ee"].shape == (n, 3) and tr["human"].shape == (n, 3)
    assert tr["goals"].shape == (3, 3) and np.all(tr["goals"][:, 2] == 0.96)
    np.testing.assert_allclose(tr["t"], DT * np.arange(1, n + 1))
    # Start-of-tick recording: the first samples are the start poses (`docs/domains.md` §2.2, §4.3).
    np.testing.assert_allclose(tr["robot_ee"][0], [0.2829, -0.0539, 0.9819], atol=2e-4)
    np.testing.assert_allclose(tr["human"][0], HUMAN_START)
    for key in ("robot_state", "human_state", "human_goal", "robot_goal", "belief", "robot_q"):
        assert len(tr[key]) == n
    np.testing.assert_allclose(tr["belief"].sum(axis=1), 1.0)
    # After each human reset status the next sample is the start position (teleport).
    resets = np.flatnonzero(np.diff(tr["human_state"]) != 0)
    for i in resets:
        if tr["human_state"][i + 1] == HumanState.RESET:
            np.testing.assert_allclose(tr["human"][i + 2], HUMAN_START)
    # Path length = sum of consecutive recorded EE distances, teleports included.
    steps = np.linalg.norm(np.diff(tr["robot_ee"], axis=0), axis=1)
    assert mechanics_run.info["robot_path_length"] == pytest.approx(steps.sum())


def test_both_agents_want_the_same_goal(same_goal_run) -> None:
    """The robot reaches goal 2 while the human works on it and waits (§4.8 step 6)."""
    r = same_goal_run
    assert r.ok, r.reason
    assert r.info["robot_wait_time"] > 0.0
    assert r.info["total_wait_time"] == pytest.approx(
        r.info["human_wait_time"] + r.info["robot_wait_time"]
    )
    tr = r.trajectories
    waiting = np.flatnonzero(tr["robot_state"] == RobotState.WAITING)
    assert len(waiting) * DT == pytest.approx(r.info["robot_wait_time"])
    # While the robot waits, the human works on that very goal.
    assert np.all(tr["human_state"][waiting] == HumanState.WORK)
    assert np.all(tr["human_goal"][waiting] == tr["robot_goal"][waiting])


def test_collab2_measures_are_path_length_and_wait(collab2_domain, same_goal_run) -> None:
    r = collab2_domain.evaluate(SAME_GOAL, seed=0)
    assert r.ok
    assert r.measures[0] == pytest.approx(same_goal_run.info["robot_path_length"])
    assert r.measures[1] == pytest.approx(same_goal_run.info["total_wait_time"])
    assert r.objective == same_goal_run.objective


def test_measures_within_ranges(collab1_domain) -> None:
    rng = np.random.default_rng(5)
    sols = collab1_domain.sample_uniform(rng, 3)
    sols[0, [1, 2, 4, 5, 7, 8]] = rng.normal(0.3, 0.5, size=6)  # needs a real repair
    for sol in sols:
        r = collab1_domain.evaluate(sol, seed=0)
        assert r.ok, r.reason
        dist, wrong = r.measures
        assert 0.05 <= dist <= 1.0
        assert 0.3 <= wrong <= 0.99 + 1e-12
        assert 0.0 < r.objective <= 100.0
        assert r.info["robot_path_length"] > 0.0 and r.info["total_wait_time"] >= 0.0
        # Extra "which region" measures from the repaired x (§4.2).
        x = r.scenario[list(S.GOAL_X_INDICES)]
        np.testing.assert_allclose(r.search_measures[:2], r.measures)
        np.testing.assert_allclose(r.search_measures[2:], S.scaled_x(x))
        for m, region in zip(r.search_measures[2:], r.info["goal_regions"]):
            assert (m >= 0) == (region == 0) and -0.16 - 1e-6 <= m <= 0.16 + 1e-6
        # Occupancy: [human, robot], each a distribution.
        assert r.occupancy.shape == (2, 32, 32)
        np.testing.assert_allclose(r.occupancy.sum(axis=(1, 2)), 1.0)


def test_repair_cost_is_the_regularisation(collab1_domain) -> None:
    theta = np.array([0.7, 0.0, 0.0, -3.0, 0.6, 0.05, 0.2, 0.61, 0.06])
    r = collab1_domain.evaluate(theta, seed=0)
    assert r.ok
    ref = MIQPRepair(regions=collab1_domain.regions).repair(S.goal_xy(theta))
    assert r.reg_cost == pytest.approx(ref.cost, abs=1e-12) and r.reg_cost > 0.1
    assert r.search_objective == pytest.approx(r.objective - r.reg_cost)
    # Dead entries are zeroed and the repaired goals are simulated.
    assert r.scenario[list(S.DEAD_INDICES)].tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_allclose(S.goal_xy(r.scenario), ref.positions)


# ------------------------------------------------------------------------------ determinism


def test_deterministic(collab1_domain, mechanics_run) -> None:
    again = collab1_domain.evaluate(MECHANICS, seed=123, record=True)  # seed unused here
    fresh = make_domain().evaluate(MECHANICS, seed=0, record=True)
    for other in (again, fresh):
        assert other.objective == mechanics_run.objective
        np.testing.assert_array_equal(other.measures, mechanics_run.measures)
        np.testing.assert_array_equal(other.occupancy, mechanics_run.occupancy)
        np.testing.assert_array_equal(
            other.trajectories["robot_ee"], mechanics_run.trajectories["robot_ee"]
        )


def test_stochastic_human_seeded(human_domain) -> None:
    theta = np.concatenate([SAME_GOAL, [2.7, 1.5]])
    a = human_domain.evaluate(theta, seed=1, record=True)
    b = human_domain.evaluate(theta, seed=1, record=True)
    c = human_domain.evaluate(theta, seed=2, record=True)
    assert a.ok and b.ok and c.ok
    assert a.objective == b.objective
    np.testing.assert_array_equal(a.trajectories["human"], b.trajectories["human"])
    assert not np.array_equal(a.trajectories["human"], c.trajectories["human"])
    assert a.info["inverse_temperature"] == pytest.approx(10**2.7)
    assert a.info["human_vel_coeff"] == 1.5 and a.info["human_penalty"] == 0.0


def test_human_search_clip_and_penalty(human_domain) -> None:
    theta = np.concatenate([MECHANICS, [4.0, 0.3]])  # dst = 0.5, dv = 0.2
    r = human_domain.evaluate(theta, seed=0)
    assert r.ok
    assert r.scenario[9] == 3.5 and r.scenario[10] == 0.5
    # Reference double square (`docs/domains.md` §4.2, §6 item 15): (dst² + dv²)².
    assert r.reg_cost == pytest.approx((0.25 + 0.04) ** 2)
    single = make_domain(HUMAN_OVERRIDES, {"human_penalty": "single"})
    assert single.evaluate(theta, seed=0).reg_cost == pytest.approx(0.29)


# ------------------------------------------------------------------------------ objectives


def test_team_performance_objective(mechanics_run) -> None:
    d = make_domain({"objective": "team_performance"})
    r = d.evaluate(MECHANICS, seed=0)
    assert r.objective == pytest.approx(100.0 - mechanics_run.objective)
    assert r.search_objective == pytest.approx(r.objective - r.reg_cost)


def test_time_limit() -> None:
    d = make_domain({"max_time": 10.0})
    r = d.evaluate(MECHANICS, seed=0, record=True)
    assert r.ok and r.objective == 10.0 and r.info["timed_out"]
    assert r.info["ticks"] == 400 and len(r.trajectories["t"]) == 400


# ------------------------------------------------------------------------------ failures


def test_repair_failure_is_a_failed_result() -> None:
    d = make_domain()
    d.repairer = MIQPRepair(regions=RegionSet.of([Rect(0.5, 0.51, 0.0, 0.01)]))
    r = d.evaluate(MECHANICS, seed=0)
    assert not r.ok and r.reason.startswith("repair failed") and "infeasible" in r.reason
    assert r.info["repair_ok"] is False


def test_repair_limits_come_from_the_config(collab1_domain) -> None:
    """The paper config's deterministic node limit and its wall-clock safety net
    (docs/deviations.md §15)."""
    assert collab1_domain.repairer.node_limit == 10_000
    assert collab1_domain.repairer.time_limit_s == 30.0


def test_repair_safety_time_limit_is_a_counted_logged_failure(caplog) -> None:
    """A hit of the wall-clock safety limit fails the scenario (counted like every failed
    evaluation) and is logged; it never yields a load-dependent result."""
    d = make_domain({"repair": {"safety_time_limit_s": 1e-9}})
    theta = np.array([0.0, 0.3, 0.3, 0.0, 0.3, 0.3, 0.0, 0.3, 0.3])  # needs a real repair
    with caplog.at_level("WARNING", logger="sasgen.domains.collab.domain"):
        r = d.evaluate(theta, seed=0)
    assert not r.ok and r.reason.startswith("repair failed: safety time limit"), r.reason
    assert r.info["repair_time_limit_hit"] is True and r.info["repair_status"] == "timelimit"
    assert any("safety time limit" in m for m in caplog.messages)
    assert make_domain().evaluate(theta, seed=0).ok  # the same scenario under the paper config


@pytest.mark.parametrize("repair, key", [
    ({"node_limit": 0}, "domain.repair.node_limit"),
    ({"node_limit": -3}, "domain.repair.node_limit"),
    ({"safety_time_limit_s": 0.0}, "domain.repair.safety_time_limit_s"),
    ({"safety_time_limit_s": float("inf")}, "domain.repair.safety_time_limit_s"),
])
def test_bad_repair_limits_name_their_key(repair, key) -> None:
    from sasgen.config import ConfigError

    with pytest.raises(ConfigError, match=key):
        make_domain({"repair": repair})


def test_two_goals_in_one_mdp_cell_fail_under_the_reference_rule() -> None:
    r = make_domain({"shared_goal_cell": "error"}).evaluate(SAME_CELL, seed=0)
    assert not r.ok and "no goal cell" in r.reason
    assert r.info["repair_status"] == "valid_input"


def test_two_goals_in_one_mdp_cell_simulate(collab1_domain) -> None:
    """The default rule (docs/deviations.md §14): the human finishes both goals of the shared
    cell and the episode ends without a timeout."""
    r = collab1_domain.evaluate(SAME_CELL, seed=0, record=True)
    assert r.ok, r.reason
    assert not r.info["timed_out"] and 0 < r.objective < collab1_domain.max_time
    assert r.info["repair_status"] == "valid_input"


def test_invalid_solutions(collab1_domain) -> None:
    with pytest.raises(ValueError):
        collab1_domain.evaluate(np.zeros(11), seed=0)
    bad = MECHANICS.copy()
    bad[1] = np.nan
    assert not collab1_domain.evaluate(bad, seed=0).ok


# ------------------------------------------------------------------------------ search side


def test_sample_uniform_per_object(collab1_domain, human_domain) -> None:
    rng = np.random.default_rng(0)
    sols = collab1_domain.sample_uniform(rng, 500)
    assert sols.shape == (500, 9)
    assert np.all(sols[:, list(S.DEAD_INDICES)] == 0.0)
    regions = S.NOMINAL_REGIONS.region_of(np.stack([sols[:, 1::3], sols[:, 2::3]], axis=-1))
    assert np.all(regions >= 0)  # every goal inside a region (region chosen per object)
    assert 0.4 < np.mean(regions == 0) < 0.6
    h = human_domain.sample_uniform(rng, 100)
    assert h.shape == (100, 11)
    assert np.all((h[:, 9] >= 2.5) & (h[:, 9] <= 3.5) & (h[:, 10] >= 0.5) & (h[:, 10] <= 2.0))


def test_sample_uniform_per_coordinate_is_the_reference() -> None:
    """``random_region=per_coordinate``: x and y of a goal pick their regions independently
    (the reference's per-coordinate bound sets), so about half the goals lie in neither region,
    each coordinate still inside its own region's range; per_object is unchanged by the option."""
    d = make_domain({"random_region": "per_coordinate"})
    sols = d.sample_uniform(np.random.default_rng(0), 2000)
    xs, ys = sols[:, 1::3], sols[:, 2::3]
    regions = S.NOMINAL_REGIONS.region_of(np.stack([xs, ys], axis=-1))
    assert 0.4 < np.mean(regions < 0) < 0.6
    in_x = [(xs >= r.xmin) & (xs <= r.xmax) for r in S.NOMINAL_REGIONS]
    in_y = [(ys >= r.ymin) & (ys <= r.ymax) for r in S.NOMINAL_REGIONS]
    assert np.all(in_x[0] | in_x[1]) and np.all(in_y[0] | in_y[1])
    assert np.all(sols[:, list(S.DEAD_INDICES)] == 0.0)
    default = make_domain().sample_uniform(np.random.default_rng(3), 50)
    same = S.sample_solutions(np.random.default_rng(3), 50, solution_dim=9)
    assert np.array_equal(default, same)
    with pytest.raises(ValueError, match="random_region"):
        make_domain({"random_region": "per_axis"})


def test_an_old_runs_settings_still_build_the_domain(caplog) -> None:
    """A run recorded before ``shared_goal_cell``, ``random_region`` and the node limit
    (``repair.time_limit_s``, no ``node_limit``) builds the domain with the old behaviour:
    the reference's shared-cell failure, per-object sampling, the legacy repair limits."""
    import copy

    from collab_fixtures import COLLAB1_VALUES

    from sasgen.domains import domain_settings

    old = copy.deepcopy(COLLAB1_VALUES)
    old.pop("shared_goal_cell")
    old.pop("random_region")
    old["repair"] = {k: v for k, v in old["repair"].items()
                     if k not in ("node_limit", "safety_time_limit_s")}
    old["repair"]["time_limit_s"] = 2.0
    with caplog.at_level("WARNING"):
        typed = domain_settings(old)
    assert "time_limit_s=2.0 is gone" in caplog.text
    assert str(typed.shared_goal_cell).endswith("error")
    assert str(typed.random_region).endswith("per_object")
    assert (typed.repair.node_limit, typed.repair.safety_time_limit_s) == (10000, 30.0)
    assert CollabDomain.upgrade_settings(COLLAB1_VALUES) == COLLAB1_VALUES  # today's: as is
    assert build_domain(old).repairer.node_limit == 10000


def test_surrogate_helpers(collab1_domain, human_domain) -> None:
    sols = torch.tensor(
        [
            [1.0, 0.6, 0.05, 2.0, 0.2, 0.6, 3.0, 0.3, 0.5],  # goal 2: 2 mm right of region 1
            [0.0, 0.78, 0.05, 0.0, 0.2, 0.9, 0.0, 0.4, 0.3],
        ],
        dtype=torch.float64,
        requires_grad=True,
    )
    inp = collab1_domain.surrogate_input(sols)
    assert inp[:, [0, 3, 6]].abs().sum() == 0 and torch.equal(inp[:, 1], sols[:, 1])
    reg = collab1_domain.surrogate_regularization(sols)
    # Row 0: goal 2 at x = 0.3 is 2 mm right of region 1 → 0.002². Row 1: 0.1² (goal 0),
    # (0.9 − 0.756)² (goal 1), and goal 2 at (0.4, 0.3): min(0.12² + 0.12², 0.102² + 0.196²).
    expected1 = 0.1**2 + 0.144**2 + min(0.12**2 + 0.12**2, 0.102**2 + 0.196**2)
    torch.testing.assert_close(reg, torch.tensor([0.002**2, expected1], dtype=torch.float64))
    reg.sum().backward()
    assert sols.grad[1, 1].item() == pytest.approx(2 * 0.1)  # d/dx (x − 0.68)²
    extra = collab1_domain.surrogate_extra_measures(sols.detach())
    torch.testing.assert_close(
        extra,
        torch.tensor([[0.08, -0.098, 0.3], [0.26, -0.098, 0.4]], dtype=torch.float64),
    )
    # Numpy inputs work too.
    np.testing.assert_allclose(
        collab1_domain.surrogate_regularization(sols.detach().numpy()), reg.detach().numpy()
    )
    # Human search adds dst² + dv² (single square on the surrogate side, §5).
    h = torch.tensor(
        [[0.0, 0.6, 0.05, 0.0, 0.2, 0.6, 0.0, 0.25, 0.6, 4.0, 0.3]], dtype=torch.float64
    )
    torch.testing.assert_close(
        human_domain.surrogate_regularization(h), torch.tensor([0.29], dtype=torch.float64)
    )


def test_collision_schedules_agree(collab1_domain) -> None:
    """The bounded self-collision schedule changes nothing but the cost (collision.py)."""
    every = make_domain({"collision_schedule": "every_tick"})
    for theta in (MECHANICS, SAME_GOAL):
        a = collab1_domain.evaluate(theta, seed=0, record=True)
        b = every.evaluate(theta, seed=0, record=True)
        assert a.objective == b.objective
        np.testing.assert_array_equal(a.trajectories["robot_q"], b.trajectories["robot_q"])
        assert a.info["collision_pair_queries"] < b.info["collision_pair_queries"]


def test_user_command_orders_agree_for_the_human(collab1_domain, human_domain) -> None:
    """The human's MDP target lies at its own height (z = 0.96), so both command orders give
    the same episode; collaboration keeps the released order (README, "Deviations")."""
    assert collab1_domain.user_command.value == "drop_z_first"
    clip = make_domain({"user_command": "clip_3d"})
    clip_human = make_domain({**HUMAN_OVERRIDES, "user_command": "clip_3d"})
    cases = [(collab1_domain, clip, MECHANICS), (collab1_domain, clip, SAME_GOAL),
             (human_domain, clip_human, np.concatenate([SAME_GOAL, [2.7, 1.5]]))]
    for released, clipped, theta in cases:
        a = released.evaluate(theta, seed=3, record=True)
        b = clipped.evaluate(theta, seed=3, record=True)
        assert a.ok and b.ok and a.objective == b.objective
        np.testing.assert_array_equal(a.measures, b.measures)
        np.testing.assert_array_equal(a.trajectories["human"], b.trajectories["human"])
        assert np.all(a.trajectories["human"][:, 2] == 0.96)
