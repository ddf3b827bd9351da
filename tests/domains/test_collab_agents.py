"""Unit tests of the collaboration agents: goal-set policy, human and robot state machines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sasgen.domains import assistance as A
from sasgen.domains.collab import (
    CollabHuman,
    CollabPolicy,
    CollabRobot,
    HumanMDP,
    HumanState,
    RobotState,
    Status,
)

GOALS_XY = np.array([[0.6, 0.15], [0.6, -0.05], [0.2, 0.7]])
GOALS = [A.make_goal(x, y) for x, y in GOALS_XY]
#: Robot EE near goal 1 with the T1 orientation: robot values order goal 1 < goal 0 < goal 2.
EE = ((0.6, -0.03, 0.96), A.GOAL_QUATERNION)


def _set_belief(pol: CollabPolicy, probs: list[float]) -> None:
    """Drives the (uniform) belief to ``probs`` with one update of Q − V = −log b."""
    pol.predictor.reset()
    pol.predictor.update([-math.log(b) for b in probs], [0.0] * len(probs))
    np.testing.assert_allclose(pol.probs, probs)


def test_goal_to_go_mapping() -> None:
    pol = CollabPolicy(goals=GOALS)
    pol.set_robot_pose(*EE)
    assert pol.mapping() == [1, 0, 1]  # closest goal other than the candidate human goal
    pol.visited = [1]
    pol.set_robot_pose(*EE)
    assert pol.mapping() == [2, 0, 0]  # 1 is done; 0 beats 2
    pol.visited = [0, 2]
    pol.set_robot_pose(*EE)
    assert pol.mapping() == [1, 1, 1]  # only goal 1 left; for human goal 1 itself: F(1) = 1
    pol.visited = [0, 1, 2]
    pol.set_robot_pose(*EE)
    assert pol.mapping() == [-1, -1, -1]
    assert pol.action() == (0.0,) * 6


def test_twist_is_belief_weighted_average_of_goal_to_go_actions() -> None:
    pol = CollabPolicy(goals=GOALS)
    _set_belief(pol, [0.7, 0.2, 0.1])
    pol.set_robot_pose(*EE)
    xi = pol.action()
    a = {j: A.target_action(EE[0], EE[1], GOALS[j].position, A.GOAL_QUATERNION) for j in (0, 1)}
    # F = [1, 0, 1]: weight 0.8 on goal 1, 0.2 on goal 0.
    expected = [0.8 * a[1][k] + 0.2 * a[0][k] for k in range(6)]
    np.testing.assert_allclose(xi, expected, atol=1e-12)


def test_at_goal_accepted_only_for_the_goal_to_go() -> None:
    pol = CollabPolicy(goals=GOALS)
    at_goal1 = ((0.6, -0.05, 0.96), A.GOAL_QUATERNION)
    _set_belief(pol, [0.98, 0.01, 0.01])
    pol.set_robot_pose(*at_goal1)
    pol.action()
    assert pol.check_at_goal() == 1 and pol.visited == [1]  # F(argmax b = 0) = 1
    pol2 = CollabPolicy(goals=GOALS)
    _set_belief(pol2, [0.01, 0.98, 0.01])
    pol2.set_robot_pose(*at_goal1)
    pol2.action()
    assert pol2.check_at_goal() is None  # the robot believes the human wants goal 1


def test_belief_moves_towards_the_goal_the_human_approaches() -> None:
    pol = CollabPolicy(goals=GOALS)
    p = [0.8, 0.15, 0.96]
    history = []
    for _ in range(200):  # walk to goal 0 (≈ 20 cm at ≤ 0.125 m/s) and stay there
        v = A.user_bot(p, GOALS_XY[0])
        pol.update_belief(p, A.user_twist(v))
        history.append(pol.probs)
        p[0] += 0.5 * 0.025 * v[0]
        p[1] += 0.5 * 0.025 * v[1]
    history = np.array(history)
    assert np.all(np.diff(history[:, 0]) >= -1e-12)  # monotone towards the approached goal
    assert history[-1, 0] == pytest.approx(0.99)  # clipped (§2.6)


def _human() -> CollabHuman:
    mdp = HumanMDP(goals=GOALS_XY)
    return CollabHuman(mdp=mdp, goals=GOALS, work_ticks=200)


def test_human_state_machine_timing_and_sticky_reset() -> None:
    h = _human()
    h.position = list(GOALS[0].position)  # at goal 0
    v, status = h.tick()
    assert status is Status.WAITING and h.state is HumanState.WAITING
    assert h.tick() == ((0.0, 0.0, 0.0), Status.WAITING)
    h.permit()
    statuses = [h.tick()[1] for _ in range(201)]
    assert statuses[:200] == [Status.NONE] * 200 and statuses[200] is Status.RESETTING
    assert h.state is HumanState.RESET and h.cur_goal == 0
    # Reset lasts until stop_reset() (the robot cannot move), then one "moving" tick.
    assert [h.tick()[1] for _ in range(5)] == [Status.NONE] * 5
    h.stop_reset()
    assert h.tick()[1] is Status.MOVING and h.cur_goal == 1 and h.reset_cond
    # Sticky: a flag cleared during work makes the next reset last one tick.
    h.position = list(GOALS[1].position)
    assert h.tick()[1] is Status.WAITING
    h.permit()
    h.stop_reset()
    for _ in range(201):
        h.tick()
    assert h.state is HumanState.RESET
    assert h.tick()[1] is Status.MOVING and h.cur_goal == 2


def test_human_motion_speed() -> None:
    h = _human()
    v, _ = h.tick()
    assert math.hypot(v[0], v[1]) == pytest.approx(0.25) and v[2] == 0.0
    p0 = list(h.position)
    h.move(v)
    assert math.dist(p0, h.position) == pytest.approx(0.25 * 0.5 * 0.025)


def test_robot_state_machine() -> None:
    pol = CollabPolicy(goals=GOALS)
    robot = CollabRobot(policy=pol, work_ticks=120, reset_ticks=120, replan_ticks=120)
    _set_belief(pol, [0.98, 0.01, 0.01])
    pol.set_robot_pose((0.6, -0.05, 0.96), A.GOAL_QUATERNION)
    xi, status, j = robot.tick(True)
    assert xi is None and status is Status.WAITING and j == 1
    robot.permit()
    out = [robot.tick(True)[1] for _ in range(121)]
    assert out[:120] == [Status.NONE] * 120 and out[120] is Status.RESETTING
    assert robot.goals_done == 1 and pol.probs == pytest.approx([1 / 3] * 3)
    out = [robot.tick(True)[1] for _ in range(121)]
    assert out[120] is Status.MOVING and robot.state is RobotState.MOVE and not robot.can_move
    # Idle until a tick with robot_inference_on; the belief is reset every idle tick.
    _set_belief(pol, [0.98, 0.01, 0.01])
    assert robot.tick(False) == (None, Status.NONE, None) and not robot.can_move
    assert pol.probs == pytest.approx([1 / 3] * 3)
    robot.tick(True)
    assert robot.can_move
    pol.set_robot_pose(*EE)
    xi, status, _ = robot.tick(True)
    assert xi is not None and status is Status.NONE
    robot.replan()
    out = [robot.tick(True)[1] for _ in range(121)]
    assert out[120] is Status.MOVING and robot.state is RobotState.MOVE and robot.can_move
