"""Tests of the MICO model and the twist → joint-velocity machinery (`docs/domains.md` §2.2, §2.3)."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pybullet
import pytest
from scipy.spatial.transform import Rotation

from sasgen.domains.robot import MicoArm, urdf_path
from sasgen.domains.robot import kinematics as K

Q0 = np.array(K.Q0)
EE_Q0 = np.array([0.2829, -0.0539, 0.9819])
R_Q0 = np.array(
    [
        [-0.0754, -0.0011, 0.9972],
        [0.9932, 0.0888, 0.0752],
        [-0.0887, 0.9960, -0.0056],
    ]
)
#: A folded configuration with the hand inside the upper arm (found by sampling).
Q_COLLIDING = [-0.3, -2.45, 0.73, -1.27, -0.12, -0.14]


@pytest.fixture
def arm(mico_arm):
    mico_arm.set_q(K.Q0)
    return mico_arm


# ------------------------------------------------------------------------------ URDF


def test_urdf_joints_limits_and_ee_frame():
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(urdf_path(), useFixedBase=True, physicsClientId=client)
        infos = {}
        for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
            info = pybullet.getJointInfo(body, j, physicsClientId=client)
            infos[info[1].decode()] = info
        movable = [n for n, i in infos.items() if i[2] != pybullet.JOINT_FIXED]
        assert movable == [f"mico_joint_{i}" for i in range(1, 7)] + [
            "mico_joint_finger_1",
            "mico_joint_finger_2",
        ]
        # Position limits: joints 2 and 3 only; continuous joints report lower > upper.
        for name in ("mico_joint_1", "mico_joint_4", "mico_joint_5", "mico_joint_6"):
            assert infos[name][8] > infos[name][9]
        assert infos["mico_joint_2"][8:10] == pytest.approx((-3.8451785, 0.7035858))
        assert infos["mico_joint_3"][8:10] == pytest.approx((-4.104090, 0.95768524))
        for finger in ("mico_joint_finger_1", "mico_joint_finger_2"):
            assert infos[finger][8:10] == pytest.approx((0.0, 1.35))
        vmax = [infos[f"mico_joint_{i}"][11] for i in range(1, 7)]
        assert vmax == pytest.approx([0.84, 0.8425, 0.83, 0.84, 0.84, 0.84])
        ee = infos["mico_link_hand_to_end_effector"]
        assert ee[2] == pybullet.JOINT_FIXED and ee[12] == b"mico_end_effector"
        # EE frame = hand frame · (xyz (0, 0, −0.1687), rpy (0, π, 0)), checked through FK.
        hand = pybullet.getLinkState(
            body, ee[16], computeForwardKinematics=True, physicsClientId=client
        )
        tip = pybullet.getLinkState(
            body, ee[0], computeForwardKinematics=True, physicsClientId=client
        )
        r_hand = Rotation.from_quat(hand[5])
        np.testing.assert_allclose(
            np.array(tip[4]), np.array(hand[4]) + r_hand.apply([0, 0, -0.1687]), atol=1e-6
        )
        rel = (r_hand.inv() * Rotation.from_quat(tip[5])).as_matrix()
        np.testing.assert_allclose(rel, Rotation.from_euler("y", math.pi).as_matrix(), atol=1e-6)
        # Every link with geometry has a collision shape (self collision in collab).
        for j in range(8):
            assert pybullet.getCollisionShapeData(body, j, physicsClientId=client)
    finally:
        pybullet.disconnect(client)


def test_arm_limits_from_urdf(arm):
    arm.client  # noqa: B018 - connect and read limits from the URDF
    assert arm.q_lower[[1, 2]] == pytest.approx([-3.8451785, -4.104090])
    assert arm.q_upper[[1, 2]] == pytest.approx([0.7035858, 0.95768524])
    assert np.all(arm.q_lower[[0, 3, 4, 5]] == -K.CONTINUOUS_LIMIT)
    assert arm.v_max == pytest.approx([0.84, 0.8425, 0.83, 0.84, 0.84, 0.84])


# ------------------------------------------------------------------------------ FK


def test_fk_of_start_configuration(arm):
    # §2.2: q0 gives EE (0.2829, -0.0539, 0.9819) and the listed rotation.
    assert np.linalg.norm(arm.ee_position() - EE_Q0) < 1e-3
    assert np.abs(arm.ee_rotation() - R_Q0).max() < 2e-4
    quat = arm.ee_quaternion()
    expected = np.array([0.4586, 0.5408, 0.4952, 0.5019])
    assert min(np.abs(quat - expected).max(), np.abs(quat + expected).max()) < 2e-4


def test_fk_rotated_init_is_mirror_image(arm):
    # §2.2: q0 with joint 1 − π gives EE (0.5351, 0.7299, 0.9819), mirrored through the base.
    q = Q0.copy()
    q[0] -= math.pi
    arm.set_q(q)
    p = arm.ee_position()
    assert np.linalg.norm(p - [0.5351, 0.7299, 0.9819]) < 1e-3
    base = np.array(K.BASE_POSITION)
    assert (p - base)[:2] == pytest.approx(-(EE_Q0 - base)[:2], abs=1e-3)


def _fd_jacobian(arm, q, eps=1e-6):
    jac = np.zeros((6, 6))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = eps
        arm.set_q(q + dq)
        p1, r1 = arm.ee_position(), Rotation.from_quat(arm.ee_quaternion())
        arm.set_q(q - dq)
        p2, r2 = arm.ee_position(), Rotation.from_quat(arm.ee_quaternion())
        jac[:3, i] = (p1 - p2) / (2 * eps)
        jac[3:, i] = (r1 * r2.inv()).as_rotvec() / (2 * eps)  # world-frame angular velocity
    arm.set_q(q)
    return jac


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobian_matches_finite_differences(arm, seed):
    rng = np.random.default_rng(seed)
    q = Q0 if seed == 0 else Q0 + rng.uniform(-0.5, 0.5, 6)
    arm.set_q(q)
    jac = arm.jacobian()
    assert jac.shape == (6, 6)
    np.testing.assert_allclose(jac, _fd_jacobian(arm, q), atol=1e-7)
    # Jacobian at an explicit q does not depend on the current state.
    arm.set_q(Q0)
    np.testing.assert_allclose(arm.jacobian(q), jac, atol=1e-12)


# ------------------------------------------------------------------------------ twist tracking


def test_feasible_twist_is_tracked_exactly(arm):
    # A twist produced by joint speeds well inside the box: the exact solve recovers them.
    qdot = np.array([0.1, -0.05, 0.1, 0.2, -0.1, 0.1])
    xi = arm.jacobian() @ qdot
    sol = arm.twist_to_joint_velocity(xi)
    assert not sol.bounded
    np.testing.assert_allclose(sol.qdot, qdot, atol=1e-10)  # max ratio 0.24 < 0.95: unscaled
    np.testing.assert_allclose(sol.achieved, xi, atol=1e-12)
    assert np.all(np.abs(sol.qdot) <= arm.v_max)
    assert not sol.joint_limit_reached  # ratio ≈ (1, 1, 1)


def test_start_configuration_is_near_a_wrist_singularity(arm):
    # At q0 (joint 5 = 0) J is ill-conditioned: a 4.5 cm/s twist already needs > vmax, which
    # is why the first teleop ticks use the bounded solver (`docs/domains.md` §2.3).
    xi = np.array([0.04, 0.02, 0.0, 0.0, 0.0, 0.0])
    assert np.abs(np.linalg.solve(arm.jacobian(), xi)).max() > 0.84
    sol = arm.twist_to_joint_velocity(xi)
    assert sol.bounded
    assert np.all(np.abs(sol.qdot) <= 0.95 * arm.v_max + 1e-12)


def test_infeasible_twist_uses_bounded_least_squares(arm):
    # 1 m/s is far beyond the joint speeds: the exact solve violates the box.
    xi = np.array([1.0, 0.5, -0.3, 0.0, 0.0, 0.4])
    jac = arm.jacobian()
    exact = np.linalg.solve(jac, xi)
    assert np.any(np.abs(exact) > arm.v_max)
    sol = arm.twist_to_joint_velocity(xi)
    assert sol.bounded
    # Before scaling the solution is the bounded least-squares optimum.
    lower, upper = -arm.v_max, arm.v_max
    reference = K.scipy_bounded_lstsq(jac, xi, lower, upper)
    unscaled = K.bounded_lstsq(jac, xi, lower, upper)
    np.testing.assert_allclose(unscaled, reference, atol=1e-8)
    np.testing.assert_allclose(sol.achieved, jac @ unscaled, atol=1e-12)
    # Then scaled to 95 % of the joint speed limits.
    assert np.max(np.abs(sol.qdot) / arm.v_max) == pytest.approx(0.95)
    assert sol.joint_limit_reached  # achieved translation far below the request


def test_velocity_scaling_to_95_percent(arm):
    # A twist whose exact solution uses 98 % of joint 1's limit: inside the box, scaled to 95 %.
    target = np.array([0.98 * 0.84, 0.1, 0.0, 0.0, 0.0, 0.0])
    xi = arm.jacobian() @ target
    sol = arm.twist_to_joint_velocity(xi)
    assert not sol.bounded
    np.testing.assert_allclose(sol.qdot, target * 0.95 / 0.98, atol=1e-10)
    np.testing.assert_allclose(sol.achieved, xi, atol=1e-12)  # ξ_opt is taken before scaling


def test_joint_limit_tolerance_bounds(arm):
    q = Q0.copy()
    q[1] = arm.q_lower[1] + 0.02  # within 0.03 of the lower limit → q̇_2 ∈ [0, vmax]
    q[2] = arm.q_upper[2] - 0.01  # within 0.03 of the upper limit → q̇_3 ∈ [−vmax, 0]
    lower, upper = arm.velocity_bounds(q)
    assert lower.tolist() == pytest.approx([-0.84, 0.0, -0.83, -0.84, -0.84, -0.84])
    assert upper.tolist() == pytest.approx([0.84, 0.8425, 0.0, 0.84, 0.84, 0.84])
    arm.set_q(q)
    jac = arm.jacobian()
    # A twist that needs q̇_2 < 0 and q̇_3 > 0 becomes a bounded solve that respects the rule.
    xi = jac @ np.array([0.0, -0.3, 0.3, 0.0, 0.0, 0.0])
    sol = arm.twist_to_joint_velocity(xi)
    assert sol.bounded
    assert sol.qdot[1] >= 0.0 and sol.qdot[2] <= 0.0
    reference = K.scipy_bounded_lstsq(jac, xi, lower, upper)
    np.testing.assert_allclose(sol.achieved, jac @ reference, atol=1e-8)
    ratio = np.max(np.abs(reference) / arm.v_max)
    np.testing.assert_allclose(sol.qdot, reference * min(1.0, 0.95 / ratio), atol=1e-8)


def test_joint_limit_flag_nan_inf_is_false(arm):
    # A zero translational component makes the ratio inf/nan → flag False even if unreachable.
    sol = arm.twist_to_joint_velocity([5.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    assert sol.bounded and not sol.joint_limit_reached


def test_integration_step_and_clip(arm):
    arm.set_q(Q0)
    arm.integrate([0.4, 0.0, 0.0, 0.0, 0.0, -0.8])
    np.testing.assert_allclose(arm.q, Q0 + 0.025 * np.array([0.4, 0, 0, 0, 0, -0.8]))
    q = Q0.copy()
    q[1] = arm.q_upper[1] - 1e-3
    arm.set_q(q)
    arm.integrate([0.0, 0.84, 0.0, 0.0, 0.0, 0.0])
    assert arm.q[1] == pytest.approx(arm.q_upper[1] - 1e-8, abs=1e-12)


def test_execute_twist_moves_the_ee_along_the_twist(arm):
    q = Q0.copy()
    q[4] = 1.0  # away from the wrist singularity of q0 (cond(J) ≈ 10)
    arm.set_q(q)
    p0 = arm.ee_position()
    xi = np.array([0.04, 0.02, 0.0, 0.0, 0.0, 0.0])
    for _ in range(10):
        arm.execute_twist(xi)
    # 10 ticks of 0.025 s: first-order motion 0.25 s · ξ_v (integration error ≪ 1 mm).
    np.testing.assert_allclose(arm.ee_position() - p0, 0.25 * xi[:3], atol=5e-4)


def test_bounded_lstsq_matches_scipy_on_random_problems():
    rng = np.random.default_rng(0)
    for _ in range(200):
        jac = rng.normal(size=(6, 6))
        xi = rng.normal(size=6) * 3.0
        v = np.abs(rng.normal(size=6)) + 0.2
        lower, upper = -v, v.copy()
        k = rng.integers(6)
        if rng.random() < 0.5:
            lower[k] = 0.0
        else:
            upper[k] = 0.0
        x = K.bounded_lstsq(jac, xi, lower, upper)
        y = K.scipy_bounded_lstsq(jac, xi, lower, upper)
        assert np.all(x >= lower) and np.all(x <= upper)
        assert np.sum((jac @ x - xi) ** 2) <= np.sum((jac @ y - xi) ** 2) + 1e-9


def test_solver_is_swappable():
    calls = []

    def solver(jac, xi, lower, upper):
        calls.append(1)
        return np.zeros(6)

    arm = MicoArm(bounded_solver=solver)
    sol = arm.twist_to_joint_velocity([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    assert calls and sol.bounded and np.all(sol.qdot == 0.0)


# ------------------------------------------------------------------------------ misc


def test_pickle_excludes_client_and_reconnects(arm):
    arm.set_q(Q0)
    p = arm.ee_position()
    clone = pickle.loads(pickle.dumps(arm))
    # The pickle holds no PyBullet handle: no client, no client id, no body id.
    assert clone._client is None
    assert "_cid" not in clone.__dict__ and "_body" not in clone.__dict__
    np.testing.assert_allclose(clone.ee_position(), p, atol=1e-12)  # reconnects, same pose
    # ... to a simulation of its own: moving the clone leaves the original where it was.
    assert clone._client is not arm._client and clone._cid != arm._cid
    clone.teleport(Q_COLLIDING)
    assert not np.allclose(clone.ee_position(), p, atol=1e-6)
    np.testing.assert_allclose(arm.ee_position(), p, atol=1e-12)
    assert clone.self_collision() and not arm.self_collision()


def test_self_collision(arm):
    arm.set_q(Q0)
    assert not arm.self_collision()
    q = Q0.copy()
    q[0] -= math.pi  # the rotated init of the collab replanning
    arm.teleport(q)
    assert not arm.self_collision()
    arm.teleport(Q_COLLIDING)
    assert arm.self_collision()
    assert ("mico_link_2", "mico_link_hand") in arm.colliding_pairs()
    # Only non-adjacent pairs are checked, and never finger 1 - finger 2.
    names = {n for pair in K.SELF_COLLISION_PAIRS for n in pair}
    assert "mico_end_effector" not in names
    assert ("mico_link_finger_1", "mico_link_finger_2") not in K.SELF_COLLISION_PAIRS
    assert ("mico_link_5", "mico_link_hand") not in K.SELF_COLLISION_PAIRS
