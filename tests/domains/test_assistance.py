"""Tests of the shared-autonomy machinery (`docs/domains.md` §2.4–§2.7, §3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sasgen.domains import assistance as A

EE_Q0_QUAT = (0.4586264426, 0.5408007272, 0.4952275281, 0.5019422825)  # FK of q0 (§2.2)


def _rot(quat) -> np.ndarray:
    return Rotation.from_quat(quat).as_matrix()


# ------------------------------------------------------------------------------ goals, §2.4


def test_target_poses():
    goal = A.make_goal(0.6, 0.05)
    assert goal.position == (0.6, 0.05, 0.96)
    t1, t2 = goal.quaternions
    np.testing.assert_allclose(_rot(t1), [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(_rot(t2), [[0, 0, -1], [-1, 0, 0], [0, 1, 0]], atol=1e-12)
    # T2 = Rz(π)·T1
    np.testing.assert_allclose(
        _rot(t2), Rotation.from_euler("z", math.pi).as_matrix() @ _rot(t1), atol=1e-12
    )


def test_quaternion_distance():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q1, q2 = Rotation.random(2, random_state=rng.integers(1 << 31)).as_quat()
        expected = (Rotation.from_quat(q2) * Rotation.from_quat(q1).inv()).magnitude()
        d = A.quat_distance(q1, q2)
        assert d == pytest.approx(expected, abs=1e-9)
        # Sign invariance (q ≡ −q) and symmetry.
        assert A.quat_distance(-q1, q2) == pytest.approx(d, abs=1e-9)
        assert A.quat_distance(q1, -q2) == pytest.approx(d, abs=1e-9)
        assert A.quat_distance(q2, q1) == pytest.approx(d, abs=1e-12)
    # The asymmetric clip [−0.999999, 0.9999999]: identical orientations give a tiny angle.
    q = (0.0, 0.0, 0.0, 1.0)
    assert A.quat_distance(q, q) == pytest.approx(2 * math.acos(0.9999999))
    assert A.quat_distance(q, (0.0, 0.0, 0.0, -1.0)) == pytest.approx(
        2 * math.pi - 2 * math.acos(-0.999999)
    )


def test_start_pose_angles_to_targets():
    # §2.2: the q0 EE orientation is 6.69° from T1 and 175.7° from T2.
    t1, t2 = A.make_goal(0.6, 0.05).quaternions
    assert math.degrees(A.quat_distance(EE_Q0_QUAT, t1)) == pytest.approx(6.69, abs=0.01)
    assert math.degrees(A.quat_distance(EE_Q0_QUAT, t2)) == pytest.approx(175.7, abs=0.05)


def test_at_goal_is_3d_and_orientation_aware():
    goals = [A.make_goal(0.6, 0.05), A.make_goal(0.6, 0.055)]
    t1 = A.GOAL_QUATERNION
    thr = A.QUAT_THRESHOLD_TELEOP
    assert A.at_goal((0.605, 0.05, 0.965), t1, goals[0], thr)  # 7 mm
    assert not A.at_goal((0.6, 0.05, 0.971), t1, goals[0], thr)  # 1.1 cm above (z counts)
    tilted = Rotation.from_euler("x", 3.0, degrees=True) * Rotation.from_quat(t1)
    assert A.at_goal((0.6, 0.05, 0.96), tilted.as_quat(), goals[0], thr)  # 3° < 3.75°
    tilted = Rotation.from_euler("x", 4.0, degrees=True) * Rotation.from_quat(t1)
    assert not A.at_goal((0.6, 0.05, 0.96), tilted.as_quat(), goals[0], thr)
    assert A.at_goal((0.6, 0.05, 0.96), tilted.as_quat(), goals[0], A.QUAT_THRESHOLD_COLLAB)
    # The flipped target T2 counts too.
    assert A.at_goal((0.6, 0.05, 0.96), A.GOAL_QUATERNION_FLIPPED, goals[0], thr)
    # First goal in index order wins when both are satisfied.
    assert A.check_at_goal((0.6, 0.053, 0.96), t1, goals, thr) == 0
    assert A.check_at_goal((0.6, 0.062, 0.96), t1, goals, thr) == 1
    assert A.check_at_goal((0.7, 0.05, 0.96), t1, goals, thr) is None


# ------------------------------------------------------------------------------ Huber, §2.5


def test_huber_values_continuous_at_delta():
    eps = 1e-9
    d = A.TRANS_DELTA
    assert A.value_translation(d) == pytest.approx(0.09275, abs=1e-12)
    assert A.value_translation(d - eps) == pytest.approx(A.value_translation(d + eps), abs=1e-7)
    th = A.ROT_DELTA
    assert A.value_rotation(th - eps) == pytest.approx(A.value_rotation(th + eps), abs=1e-9)
    assert A.value_rotation(th) == pytest.approx(0.07 * (0.5 * 0.20 * th + 0.01 * th))
    # Costs: τ·M far, τ·(K d + c) near; continuous at δ too.
    assert A.cost_translation(0.5) == pytest.approx(0.1 * 2.45)
    assert A.cost_translation(0.0) == pytest.approx(0.1 * 0.2)
    assert A.cost_translation(d) == pytest.approx(A.cost_translation(d + eps), abs=1e-7)
    assert A.cost_rotation(1.0) == pytest.approx(0.1 * 0.07 * 0.21)
    assert A.cost_rotation(th) == pytest.approx(A.cost_rotation(th + eps), abs=1e-9)
    # Slopes: V_t grows with M_t = 2.45 far away, V_r with w_r·M_r.
    assert A.value_translation(1.0) - A.value_translation(0.5) == pytest.approx(0.5 * 2.45)


def test_action_magnitudes_far_away():
    p_t = (0.6, 0.05, 0.96)
    a_v = A.action_translation((0.3, -0.05, 0.98), p_t)
    assert math.hypot(*a_v) == pytest.approx(2.45 / 40.0)  # 0.06125 m/s
    direction = np.subtract(p_t, (0.3, -0.05, 0.98))
    np.testing.assert_allclose(np.array(a_v) / 0.06125, direction / np.linalg.norm(direction))
    theta = A.quat_distance(EE_Q0_QUAT, A.GOAL_QUATERNION_FLIPPED)  # 175.7°: far
    a_w = A.action_rotation(EE_Q0_QUAT, A.GOAL_QUATERNION_FLIPPED, theta)
    assert math.hypot(*a_w) == pytest.approx(0.07 * 0.21 / 0.05)  # 0.294 rad/s


def test_action_slows_down_near_target():
    p_t = (0.6, 0.05, 0.96)
    near = A.action_translation((0.61, 0.05, 0.96), p_t)  # D = 1 cm < 2 cm
    g = 0.2 + 32.142857142857146 * 0.01  # c_t Δ/D + K_t Δ, |·|
    assert math.hypot(*near) == pytest.approx(g * 0.5 / 40.0)
    assert A.action_translation(p_t, p_t) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("target", [A.GOAL_QUATERNION, A.GOAL_QUATERNION_FLIPPED])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_rotation_action_turns_towards_target(target, sign):
    # Applying the action for a short time reduces the angle, whichever quaternion sign.
    q = tuple(sign * v for v in EE_Q0_QUAT)
    theta = A.quat_distance(q, target)
    a_w = A.action_rotation(q, target, theta)
    _, q2 = A.apply_twist((0.0, 0.0, 0.0), q, (0.0, 0.0, 0.0, *a_w), dt=0.05)
    assert A.quat_distance(q2, target) < theta
    # The rotation axis is the shortest one: the action is parallel to the relative rotvec.
    rotvec = (Rotation.from_quat(target) * Rotation.from_quat(q).inv()).as_rotvec()
    np.testing.assert_allclose(
        np.array(a_w) / np.linalg.norm(a_w), rotvec / np.linalg.norm(rotvec), atol=1e-9
    )


def test_apply_twist_world_frame_rotation():
    q = tuple(Rotation.from_euler("xyz", [0.3, -0.2, 0.1]).as_quat())
    twist = (0.1, 0.0, -0.2, 0.0, 0.0, 2.0)
    p2, q2 = A.apply_twist((1.0, 2.0, 3.0), q, twist, dt=0.1)
    assert p2 == pytest.approx((1.01, 2.0, 2.98))
    expected = Rotation.from_rotvec([0, 0, 0.2]) * Rotation.from_quat(q)  # world frame: R' = ΔR·R
    assert (Rotation.from_quat(q2) * expected.inv()).magnitude() < 1e-12
    # ‖ω‖ ≤ 1e-3: rotation ignored.
    _, q3 = A.apply_twist((0.0, 0.0, 0.0), q, (0, 0, 0, 0, 0, 5e-4))
    assert q3 == pytest.approx(q)


def test_min_value_target_and_q_value():
    goal = A.make_goal(0.6, 0.05)
    p = (0.40, 0.0, 0.98)
    u = A.user_twist(A.user_bot(p, goal.position))
    ev = A.evaluate_goal(p, EE_Q0_QUAT, u, goal, act_after_user=True)
    assert ev.target == 0  # T1 is 6.7° away, T2 175.7°
    d = math.dist(p, goal.position)
    theta = A.quat_distance(EE_Q0_QUAT, A.GOAL_QUATERNION)
    assert ev.value == pytest.approx(A.value_translation(d) + A.value_rotation(theta))
    p2 = tuple(pi + 0.1 * ui for pi, ui in zip(p, u[:3]))
    d2 = math.dist(p2, goal.position)
    expected_q = (
        A.cost_translation(d)
        + A.value_translation(d2)
        + A.cost_rotation(theta)
        + A.value_rotation(theta)
    )
    assert ev.q_value == pytest.approx(expected_q)
    # Moving towards the goal: Q − V = τ·M_t − M_t·τ·|u| > 0 but small.
    assert 0.0 < ev.q_value - ev.value < 0.1 * 2.45
    # The teleop action is evaluated after the user action; collab at the current pose.
    np.testing.assert_allclose(ev.action[:3], A.action_translation(p2, goal.position))
    ev_c = A.evaluate_goal(p, EE_Q0_QUAT, u, goal, act_after_user=False)
    np.testing.assert_allclose(ev_c.action[:3], A.action_translation(p, goal.position))


# ------------------------------------------------------------------------------ belief, §2.6


def test_belief_update_and_clip():
    pred = A.GoalPredictor(n_goals=2)
    assert pred.probs == pytest.approx([0.5, 0.5])
    pred.update([1.0, 0.5], [0.8, 0.5])  # Q − V = 0.2 vs 0: goal 1 more likely
    b1 = 1.0 / (1.0 + math.exp(-0.2))
    assert pred.probs == pytest.approx([1 - b1, b1])
    for _ in range(100):
        pred.update([1.0, 0.5], [0.8, 0.5])
    assert pred.probs == pytest.approx([0.01, 0.99], abs=1e-12)  # clipped at 0.99
    assert max(pred.probs) <= 0.99 + 1e-15
    assert sum(pred.probs) == pytest.approx(1.0)
    pred.update([math.nan, 0.0], [0.0, 0.0])  # nan: no update
    assert pred.probs == pytest.approx([0.01, 0.99], abs=1e-12)
    pred.reset()
    assert pred.probs == pytest.approx([0.5, 0.5])


def test_belief_clip_three_goals():
    pred = A.GoalPredictor(n_goals=3)
    pred.update([0.0, 10.0, 10.0], [0.0, 0.0, 0.0])  # b ≈ (1, e⁻¹⁰, e⁻¹⁰)/Z > 0.99
    b = pred.probs
    raw = np.array([1.0, math.exp(-10), math.exp(-10)])
    raw /= raw.sum()
    share = (raw[0] - 0.99) / 2
    assert b == pytest.approx([0.99, raw[1] + share, raw[2] + share], abs=1e-12)
    np.testing.assert_allclose(pred.log_probs, np.log(b))


# ------------------------------------------------------------------------------ user, §2.7


def test_user_bot_and_twist():
    v = A.user_bot((0.3, 0.0, 0.98), (0.31, 0.005, 0.5))
    assert v == pytest.approx((0.1, 0.05, 0.0))  # 10·Δ, z dropped, below the cap
    v = A.user_bot((0.3, 0.0, 0.98), (0.6, 0.4, 0.96))
    assert math.hypot(*v) == pytest.approx(0.25)
    assert v[0] / v[1] == pytest.approx(0.3 / 0.4)
    u = A.user_twist(v)
    assert math.hypot(*u[:3]) == pytest.approx(0.05)  # max user EE speed 0.05 m/s
    assert u[2:] == (0.0, 0.0, 0.0, 0.0)


def test_user_command_orders_differ_by_the_vertical_offset():
    # 10·Δ = (0.1, 0.05, -0.2): the released order drops z first, so the planar command is
    # below the cap and stays (0.1, 0.05); clip_3d caps the 3-D norm (0.229 < 0.25: no cap yet).
    p, target = (0.3, 0.0, 0.98), (0.31, 0.005, 0.96)
    v, n = A.user_command(p, target, clip_3d=False)
    assert v == pytest.approx((0.1, 0.05, 0.0)) and n == pytest.approx(math.hypot(0.1, 0.05))
    v, n = A.user_command(p, target, clip_3d=True)
    assert v == pytest.approx((0.1, 0.05, 0.0)) and n == pytest.approx(math.sqrt(0.0525))
    # A 16.5 cm drop (the paper's W_0 at z = 0.795 below the EE at 0.96): 10·Δ = (0.2, 0, -1.65).
    # clip_3d scales the whole vector to 0.25, so only 0.25·0.2/1.662 = 0.030 is left in x;
    # the released order keeps the full planar 0.2.
    p, target = (0.3, 0.0, 0.96), (0.32, 0.0, 0.795)
    v_rel, n_rel = A.user_command(p, target, clip_3d=False)
    v_3d, n_3d = A.user_command(p, target, clip_3d=True)
    assert v_rel == pytest.approx((0.2, 0.0, 0.0)) and n_rel == pytest.approx(0.2)
    assert v_3d[0] == pytest.approx(0.25 * 0.2 / math.hypot(0.2, 1.65)) and v_3d[2] == 0.0
    assert n_3d == pytest.approx(0.25)  # the advance test reads the capped 3-D norm
    # user_bot is the command alone, in the released order unless asked.
    assert A.user_bot(p, target) == v_rel
    assert A.user_bot(p, target, clip_3d=True) == v_3d


# ------------------------------------------------------------------------------ twists, §3.3


def test_hindsight_and_blend_twists():
    a0 = (0.06, 0.0, 0.0, 0.0, 0.0, 0.1)
    a1 = (0.0, 0.06, 0.0, 0.0, 0.1, 0.0)
    u = (0.01, 0.02, 0.0, 0.0, 0.0, 0.0)
    xi = A.hindsight_twist((a0, a1), (0.25, 0.75), u)
    np.testing.assert_allclose(xi, 0.25 * np.array(a0) + 0.75 * np.array(a1) + u)
    # Blending: confident (0.71 − 0.29 > 0.4) → a_argmax + u; otherwise pure teleop.
    np.testing.assert_allclose(A.blend_twist((a0, a1), (0.29, 0.71), u), np.add(a1, u))
    assert A.blend_twist((a0, a1), (0.31, 0.69), u) == u
