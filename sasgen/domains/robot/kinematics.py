"""Kinematic Kinova MICO arm on PyBullet: FK, Jacobian, twist → joint motion, self collision.

The arm is driven purely kinematically (`domains.md` §0, §7): joint positions are written with
``resetJointStatesMultiDof``, poses read with ``getLinkState``; there is no ``stepSimulation``.
Every tick that the robot acts, a world-frame EE twist is turned into joint velocities by the
box-bounded least-squares rule of `domains.md` §2.3 and integrated with ``dt = 0.025``.

A :class:`MicoArm` owns one PyBullet DIRECT :class:`~pybullet_utils.bullet_client.BulletClient`,
created lazily on first use in each process and never pickled, so domain objects holding an arm
can be shipped to worker processes (`ecosystem.md` §4).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from importlib import resources
from typing import Any, NamedTuple

import numpy as np
import pybullet
from scipy.linalg import lapack

__all__ = [
    "ARM_JOINT_NAMES",
    "BASE_POSITION",
    "CONTINUOUS_LIMIT",
    "DT",
    "EE_LINK_NAME",
    "FINGER_JOINT_NAMES",
    "JOINT_LIMIT_TOLERANCE",
    "MicoArm",
    "Q0",
    "SELF_COLLISION_PAIRS",
    "TwistSolution",
    "VELOCITY_SCALE",
    "bounded_lstsq",
    "urdf_path",
]

# ---------------------------------------------------------------------------------- constants

#: Robot base translation, identity rotation (`domains.md` §2.2, ``start_robot_pos``).
BASE_POSITION: tuple[float, float, float] = (0.409, 0.338, 0.795)
#: Start configuration of every evaluation (`domains.md` §2.2, ``start_config``).
Q0: tuple[float, ...] = (-2.38, -0.43, -0.28, -0.75, 0.0, 3.55)
#: Servo integration step, hard-coded in the simulated ``Mico.Servo`` (`domains.md` §2.3 step 6).
DT = 0.025
#: Joint-limit tolerance of the velocity bounds (`domains.md` §2.3 step 3).
JOINT_LIMIT_TOLERANCE = 0.03
#: Velocity scaling threshold (`domains.md` §2.3 step 5).
VELOCITY_SCALE = 0.95
#: Joint-limit flag threshold on the achieved/desired translational ratio (§2.3 step 4).
JOINT_LIMIT_RATIO = 0.6
#: Position limits OpenRAVE gives circular (continuous) joints (`domains.md` §2.2).
CONTINUOUS_LIMIT = 1e4
#: Clip margin of the integration (`domains.md` §2.3 step 6).
_CLIP_EPS = 1e-8

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"mico_joint_{i}" for i in range(1, 7))
FINGER_JOINT_NAMES: tuple[str, ...] = ("mico_joint_finger_1", "mico_joint_finger_2")
EE_LINK_NAME = "mico_end_effector"
BASE_LINK_NAME = "mico_link_base"

#: Link pairs checked by :meth:`MicoArm.self_collision` (collaboration replanning, §4.7).
#:
#: Of the 36 pairs of the 9 links with geometry (base, links 1-5, hand, finger 1, finger 2;
#: the end-effector frame has none), these are excluded:
#:
#: * the 8 parent-child pairs (base-1, 1-2, 2-3, 3-4, 4-5, 5-hand, hand-finger 1,
#:   hand-finger 2): they share a joint, so their primitives touch in every configuration
#:   (OpenRAVE's "adjacent links");
#: * finger 1 - finger 2 (disabled in ``mico.srdf``, `domains.md` §4.7);
#: * 13 pairs that cannot touch. Sampling 200 000 random configurations (joint 1 and 4-6 in
#:   [-π, π], joints 2 and 3 inside their limits, fingers at 0 as in the simulation) gave a
#:   minimum separation of at least 5 cm for each of them: link 3 against everything distal to
#:   link 4, link 4 - hand and fingers, link 5 - fingers (the 60-degree wrist cannot fold back on
#:   itself or on the forearm), link 1 - links 3 and 4, link 2 - link 4 and base - link 3.
#:
#: The 14 pairs kept either collided in some sampled configuration (the hand, fingers and wrist
#: folding back onto the base column, shoulder or upper arm) or came within 3 cm of it (base -
#: link 2: 2.8 cm, link 1 - link 5: 1.0 cm, link 2 - link 5: 2.3 cm), so they are kept as a
#: safety margin for configurations the sampling missed. Neither q0 nor the rotated init
#: (q0 with joint 1 - π) is in collision. This set approximates OpenRAVE's non-adjacent mesh
#: pairs; replanning frequency may differ from the paper (`domains.md` §7, §9).
SELF_COLLISION_PAIRS: tuple[tuple[str, str], ...] = (
    ("mico_link_base", "mico_link_2"),
    ("mico_link_base", "mico_link_4"),
    ("mico_link_base", "mico_link_5"),
    ("mico_link_base", "mico_link_hand"),
    ("mico_link_base", "mico_link_finger_1"),
    ("mico_link_base", "mico_link_finger_2"),
    ("mico_link_1", "mico_link_5"),
    ("mico_link_1", "mico_link_hand"),
    ("mico_link_1", "mico_link_finger_1"),
    ("mico_link_1", "mico_link_finger_2"),
    ("mico_link_2", "mico_link_5"),
    ("mico_link_2", "mico_link_hand"),
    ("mico_link_2", "mico_link_finger_1"),
    ("mico_link_2", "mico_link_finger_2"),
)


def urdf_path() -> str:
    """Filesystem path of the packaged ``mico.urdf`` (`domains.md` §2.2)."""
    return str(resources.files("sasgen.domains.robot").joinpath("mico.urdf"))


# ---------------------------------------------------------------------------------- solver


def bounded_lstsq(
    jacobian: np.ndarray, twist: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """Box-bounded linear least squares ``argmin ½‖J x − ξ‖²`` s.t. ``lower ≤ x ≤ upper``.

    Stands in for OpenRAVE/prpy's ``fmin_l_bfgs_b`` (`domains.md` §2.3 step 3, "an exact
    bounded least-squares solve is an acceptable substitute"). Only called when the plain
    solution of ``J x = ξ`` violates a bound, which is rare, so SciPy's BVLS is used here.
    This is the single place to swap the solver (pass ``bounded_solver=`` to :class:`MicoArm`).

    Args:
        jacobian: ``(6, 6)`` EE Jacobian.
        twist: ``(6,)`` desired twist.
        lower: ``(6,)`` lower bounds.
        upper: ``(6,)`` upper bounds (``upper > lower``).

    Returns:
        ``(6,)`` joint velocities inside the bounds.
    """
    from scipy.optimize import lsq_linear  # imported lazily: off the hot path

    result = lsq_linear(jacobian, twist, bounds=(lower, upper), method="bvls")
    return np.clip(result.x, lower, upper)


BoundedSolver = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class TwistSolution(NamedTuple):
    """Result of :meth:`MicoArm.twist_to_joint_velocity` (`domains.md` §2.3 steps 3-5).

    Attributes:
        qdot: ``(6,)`` joint velocities after the 0.95 velocity scaling.
        achieved: ``(6,)`` achieved twist ``ξ_opt = J q̇`` (before the scaling).
        joint_limit_reached: ``‖(ξ_opt / ξ)[0:3]‖ < 0.6`` (False on nan/inf).
        bounded: Whether the bounded solver was needed (a bound was active).
    """

    qdot: np.ndarray
    achieved: np.ndarray
    joint_limit_reached: bool
    bounded: bool


# ---------------------------------------------------------------------------------- arm


class MicoArm:
    """A kinematic MICO arm in its own PyBullet DIRECT client (`domains.md` §2.2, §2.3, §7).

    The arm state is the 6-vector of arm joint positions ``q`` (fingers stay at 0, never
    commanded). PyBullet is used for forward kinematics, the Jacobian and self collision; the
    joint state in PyBullet is synchronised lazily from ``q`` before each query.

    Attributes:
        base_position: World position of ``mico_link_base`` (identity orientation).
        q_lower, q_upper: ``(6,)`` position limits (continuous joints: ±1e4 as in OpenRAVE).
        v_max: ``(6,)`` joint velocity limits (URDF ``velocity``).
        bounded_solver: The box-bounded least-squares solver (swappable).
    """

    def __init__(
        self,
        *,
        base_position: Sequence[float] = BASE_POSITION,
        q_init: Sequence[float] = Q0,
        urdf: str | None = None,
        bounded_solver: BoundedSolver = bounded_lstsq,
    ) -> None:
        """Creates the arm; the PyBullet client is only started on first use.

        Args:
            base_position: Base translation (world frame).
            q_init: Initial arm configuration (6 values).
            urdf: URDF file; defaults to the packaged ``mico.urdf``.
            bounded_solver: ``f(J, ξ, lower, upper) -> q̇`` used when a bound is active.
        """
        self.base_position = tuple(float(v) for v in base_position)
        self.urdf = urdf or urdf_path()
        self.bounded_solver = bounded_solver
        self._q = np.array(q_init, dtype=np.float64)
        if self._q.shape != (6,):
            raise ValueError(f"q_init must have 6 values, got {self._q.shape}")
        # Filled from the URDF on connect (kept after unpickling to avoid a reconnect for
        # attribute access); defaults here are the §2.2 values.
        self.q_lower = np.array([-CONTINUOUS_LIMIT, -3.8451785, -4.104090] + [-CONTINUOUS_LIMIT] * 3)
        self.q_upper = np.array([CONTINUOUS_LIMIT, 0.7035858, 0.95768524] + [CONTINUOUS_LIMIT] * 3)
        self.v_max = np.array([0.84, 0.8425, 0.83, 0.84, 0.84, 0.84])
        self._client: Any = None
        self._pid: int | None = None
        self._synced = False
        self._init_limits()

    # ------------------------------------------------------------------ pickling / client

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in ("_client", "_cid", "_body", "_pid"):
            state.pop(key, None)
        state["_client"] = None
        state["_pid"] = None
        state["_synced"] = False
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def _init_limits(self) -> None:
        self._lo_clip = self.q_lower + _CLIP_EPS
        self._hi_clip = self.q_upper - _CLIP_EPS
        self._lo_tol = self.q_lower + JOINT_LIMIT_TOLERANCE
        self._hi_tol = self.q_upper - JOINT_LIMIT_TOLERANCE
        self._inv_vmax = 1.0 / self.v_max

    @property
    def client(self) -> Any:
        """The process-local PyBullet DIRECT ``BulletClient`` (created on first access)."""
        if self._client is None or self._pid != os.getpid():
            self._connect()
        return self._client

    def _connect(self) -> None:
        from pybullet_utils import bullet_client

        client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        body = client.loadURDF(
            self.urdf, basePosition=self.base_position, baseOrientation=(0, 0, 0, 1),
            useFixedBase=True,
        )
        joints: dict[str, int] = {}
        links: dict[str, int] = {BASE_LINK_NAME: -1}
        for j in range(client.getNumJoints(body)):
            info = client.getJointInfo(body, j)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        self._client, self._cid, self._body, self._pid = client, client._client, body, os.getpid()
        self.joint_index: dict[str, int] = joints
        self.link_index: dict[str, int] = links
        self._arm_joints = [joints[n] for n in ARM_JOINT_NAMES]
        self._finger_joints = [joints[n] for n in FINGER_JOINT_NAMES]
        self._movable = sorted(
            j for j in range(client.getNumJoints(body))
            if client.getJointInfo(body, j)[2] != pybullet.JOINT_FIXED
        )
        # Column of each arm joint among the movable joints passed to calculateJacobian.
        self._jac_cols = [self._movable.index(j) for j in self._arm_joints]
        self._ee = links[EE_LINK_NAME]
        lower, upper, vmax = [], [], []
        for j in self._arm_joints:
            info = client.getJointInfo(body, j)
            if info[8] <= info[9]:  # limited (revolute) joint
                lower.append(info[8])
                upper.append(info[9])
            else:  # continuous joint: PyBullet reports lower 0 > upper -1
                lower.append(-CONTINUOUS_LIMIT)
                upper.append(CONTINUOUS_LIMIT)
            vmax.append(info[11])
        self.q_lower, self.q_upper, self.v_max = np.array(lower), np.array(upper), np.array(vmax)
        self._init_limits()
        self._q_all = [0.0] * len(self._movable)  # finger joints stay at 0
        self._zeros = [0.0] * len(self._movable)
        self._collision_pairs = [
            (links[a], links[b]) for a, b in SELF_COLLISION_PAIRS
        ]
        for j in self._finger_joints:
            client.resetJointState(body, j, 0.0)
        self._synced = False

    @property
    def body(self) -> int:
        """PyBullet body id of the robot (connects if needed)."""
        self.client  # noqa: B018 - ensures the connection
        return self._body

    # ------------------------------------------------------------------ state

    @property
    def q(self) -> np.ndarray:
        """Current arm configuration ``(6,)`` (a copy)."""
        return self._q.copy()

    def set_q(self, q: Sequence[float]) -> None:
        """Sets the arm configuration (no clipping, no motion: a state write)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (6,):
            raise ValueError(f"q must have 6 values, got {q.shape}")
        self._q = q.copy()
        self._synced = False

    def teleport(self, q: Sequence[float]) -> None:
        """Teleports the arm to ``q`` (collab resets / replanning flips, `domains.md` §4.7)."""
        self.set_q(q)

    def _sync(self) -> None:
        if self._client is None or self._pid != os.getpid():
            self._connect()
        if not self._synced:
            pybullet.resetJointStatesMultiDof(
                self._body, self._arm_joints, [[v] for v in self._q.tolist()],
                physicsClientId=self._cid,
            )
            self._synced = True

    # ------------------------------------------------------------------ kinematics

    def ee_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Forward kinematics of the EE frame ``mico_end_effector`` at the current ``q``.

        Returns:
            ``(position (x, y, z), quaternion (x, y, z, w))``, world frame, plain tuples.
        """
        self._sync()
        # Index 0/1 = link COM frame in double precision; the EE link has a zero inertial
        # offset so it coincides with the link frame (indices 4/5 are float32-rounded).
        state = pybullet.getLinkState(
            self._body, self._ee, computeForwardKinematics=True, physicsClientId=self._cid
        )
        return state[0], state[1]

    def ee_position(self) -> np.ndarray:
        """EE position ``(3,)``."""
        return np.array(self.ee_pose()[0])

    def ee_quaternion(self) -> np.ndarray:
        """EE orientation quaternion ``(x, y, z, w)``, shape ``(4,)``."""
        return np.array(self.ee_pose()[1])

    def ee_rotation(self) -> np.ndarray:
        """EE rotation matrix ``(3, 3)`` (columns = EE axes in the world frame)."""
        quat = self.ee_pose()[1]
        return np.array(pybullet.getMatrixFromQuaternion(quat)).reshape(3, 3)

    def jacobian(self, q: Sequence[float] | None = None) -> np.ndarray:
        """World-frame EE Jacobian ``(6, 6)``: linear rows stacked on angular rows.

        Computed at the EE origin with ``calculateJacobian`` over all movable joints (fingers at
        0), keeping the 6 arm columns (`domains.md` §2.3 step 2, §7).

        Args:
            q: Configuration (default: the current one).
        """
        if self._client is None or self._pid != os.getpid():
            self._connect()
        q_all = self._q_all
        qs = self._q.tolist() if q is None else [float(v) for v in q]
        for col, v in zip(self._jac_cols, qs):
            q_all[col] = v
        lin, ang = pybullet.calculateJacobian(
            self._body, self._ee, (0.0, 0.0, 0.0), q_all, self._zeros, self._zeros,
            physicsClientId=self._cid,
        )
        jac = np.array(lin + ang)  # (6, n_movable)
        if jac.shape[1] != 6 or self._jac_cols != list(range(6)):
            jac = jac[:, self._jac_cols]
        return jac

    # ------------------------------------------------------------------ twist execution

    def velocity_bounds(self, q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Joint-velocity box of `domains.md` §2.3 step 3 at ``q`` (default: current).

        ``|q̇_i| ≤ vmax_i``; ``[0, vmax_i]`` when ``q_i ≤ qmin_i + 0.03``; ``[−vmax_i, 0]``
        when ``q_i ≥ qmax_i − 0.03``.
        """
        q = self._q if q is None else np.asarray(q, dtype=np.float64)
        lower = np.where(q <= self._lo_tol, 0.0, -self.v_max)
        upper = np.where(q >= self._hi_tol, 0.0, self.v_max)
        return lower, upper

    def twist_to_joint_velocity(self, twist: Sequence[float]) -> TwistSolution:
        """Joint velocities for a world-frame EE twist (`domains.md` §2.3 steps 2-5).

        Exact solve of ``J q̇ = ξ`` (LAPACK ``dgesv``) when it lies inside the velocity box,
        otherwise the bounded least-squares solver. Then the achieved twist, the joint-limit
        flag and the 0.95 velocity scaling.

        Args:
            twist: ``[v (3), ω (3)]`` at the EE origin, world frame.
        """
        xi = np.asarray(twist, dtype=np.float64)
        jac = self.jacobian()
        q = self._q
        lower = -self.v_max
        upper = self.v_max
        near_lo = q <= self._lo_tol
        near_hi = q >= self._hi_tol
        if near_lo.any() or near_hi.any():
            lower = np.where(near_lo, 0.0, lower)
            upper = np.where(near_hi, 0.0, upper)
        _, _, qdot, info = lapack.dgesv(jac, xi)
        bounded = info != 0 or bool(((qdot < lower) | (qdot > upper)).any())
        if bounded:
            qdot = self.bounded_solver(jac, xi, lower, upper)
        achieved = jac @ qdot
        # Joint-limit flag, §2.3 step 4: element-wise ratio; a zero desired component gives
        # inf or nan in numpy and makes the flag False.
        a0, a1, a2 = achieved[0], achieved[1], achieved[2]
        x0, x1, x2 = xi[0], xi[1], xi[2]
        if x0 == 0.0 or x1 == 0.0 or x2 == 0.0:
            limit = False
        else:
            ratio = math.hypot(a0 / x0, a1 / x1, a2 / x2)
            limit = ratio < JOINT_LIMIT_RATIO  # False for nan / inf
        ratio_max = float(np.max(np.abs(qdot) * self._inv_vmax))
        if ratio_max > VELOCITY_SCALE:
            qdot = qdot * (VELOCITY_SCALE / ratio_max)
        return TwistSolution(qdot, achieved, bool(limit), bounded)

    def integrate(self, qdot: np.ndarray) -> None:
        """``q ← clip(q + 0.025·q̇, qmin + 1e-8, qmax − 1e-8)`` (`domains.md` §2.3 step 6)."""
        q = self._q + DT * qdot
        np.clip(q, self._lo_clip, self._hi_clip, out=q)
        self._q = q
        self._synced = False

    def execute_twist(self, twist: Sequence[float]) -> TwistSolution:
        """Solves for the joint velocities of ``twist`` and integrates one servo step."""
        solution = self.twist_to_joint_velocity(twist)
        self.integrate(solution.qdot)
        return solution

    # ------------------------------------------------------------------ self collision

    def self_collision(self) -> bool:
        """True if any pair of :data:`SELF_COLLISION_PAIRS` touches at the current ``q``.

        One ``getClosestPoints(distance=0)`` per pair (the expensive call: ~10 µs per pair,
        ~0.2 ms per check; collaboration only, `domains.md` §4.7, §7).
        """
        self._sync()
        body, cid = self._body, self._cid
        for link_a, link_b in self._collision_pairs:
            if pybullet.getClosestPoints(
                body, body, 0.0, link_a, link_b, physicsClientId=cid
            ):
                return True
        return False

    def colliding_pairs(self) -> list[tuple[str, str]]:
        """All colliding pairs of :data:`SELF_COLLISION_PAIRS` (diagnostics, tests)."""
        self._sync()
        names = {v: k for k, v in self.link_index.items()}
        return [
            (names[a], names[b])
            for a, b in self._collision_pairs
            if pybullet.getClosestPoints(
                self._body, self._body, 0.0, a, b, physicsClientId=self._cid
            )
        ]
