"""Kinematic Kinova MICO arm on PyBullet: FK, Jacobian, twist → joint motion, self collision.

The arm is driven purely kinematically (`docs/domains.md` §0, §7): joint positions are written with
``resetJointStatesMultiDof``, poses read with ``getLinkState``; there is no ``stepSimulation``.
Every tick that the robot acts, a world-frame EE twist is turned into joint velocities by the
box-bounded least-squares rule of `docs/domains.md` §2.3 and integrated with ``dt = 0.025``.

A :class:`MicoArm` owns one PyBullet DIRECT :class:`~pybullet_utils.bullet_client.BulletClient`,
created lazily on first use in each process and never pickled, so domain objects holding an arm
can be shipped to worker processes (`docs/libraries.md` §4).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from importlib import resources
from itertools import chain
from typing import Any, NamedTuple

import numpy as np
from scipy.linalg import lapack

from sasgen.quiet import close_client, import_pybullet, open_direct_client

pybullet = import_pybullet()

_chain = chain.from_iterable
_dgesv = lapack.dgesv
_dposv = lapack.dposv

#: This process's id, renewed in a forked child. A :class:`MicoArm` compares it with the id of
#: the process that opened its client on every query, to reconnect after a fork; reading a
#: module global costs nothing, while ``os.getpid()`` is a system call (~1.5 µs on the
#: project's VMs, two per collaboration tick).
_process_id = os.getpid()


def _renew_process_id() -> None:
    global _process_id
    _process_id = os.getpid()


os.register_at_fork(after_in_child=_renew_process_id)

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
    "scipy_bounded_lstsq",
    "urdf_path",
]

# ---------------------------------------------------------------------------------- constants

#: Robot base translation, identity rotation (`docs/domains.md` §2.2, ``start_robot_pos``).
BASE_POSITION: tuple[float, float, float] = (0.409, 0.338, 0.795)
#: Start configuration of every evaluation (`docs/domains.md` §2.2, ``start_config``).
Q0: tuple[float, ...] = (-2.38, -0.43, -0.28, -0.75, 0.0, 3.55)
#: Servo integration step, hard-coded in the simulated ``Mico.Servo`` (`docs/domains.md` §2.3 step 6).
DT = 0.025
#: Joint-limit tolerance of the velocity bounds (`docs/domains.md` §2.3 step 3).
JOINT_LIMIT_TOLERANCE = 0.03
#: Velocity scaling threshold (`docs/domains.md` §2.3 step 5).
VELOCITY_SCALE = 0.95
#: Joint-limit flag threshold on the achieved/desired translational ratio (§2.3 step 4).
JOINT_LIMIT_RATIO = 0.6
#: Position limits OpenRAVE gives circular (continuous) joints (`docs/domains.md` §2.2).
CONTINUOUS_LIMIT = 1e4
#: Clip margin of the integration (`docs/domains.md` §2.3 step 6).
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
#: * finger 1 - finger 2 (disabled in ``mico.srdf``, `docs/domains.md` §4.7);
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
#: pairs; replanning frequency may differ from the paper (`docs/domains.md` §7, §9).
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
    """Filesystem path of the packaged ``mico.urdf`` (`docs/domains.md` §2.2)."""
    return str(resources.files("sasgen.domains.robot").joinpath("mico.urdf"))


# ---------------------------------------------------------------------------------- solver


def bounded_lstsq(
    jacobian: np.ndarray, twist: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """Box-bounded linear least squares ``argmin ½‖J x − ξ‖²`` s.t. ``lower ≤ x ≤ upper``.

    Stands in for prpy's ``fmin_l_bfgs_b`` (`docs/domains.md` §2.3 step 3: "an exact bounded
    least-squares solve is an acceptable substitute"). Active-set BVLS (Stark & Parker 1995)
    on the normal equations ``G = JᵀJ``, ``c = Jᵀξ``, started from the feasible point nearest
    0 with every variable free (here ``lower ≤ 0 ≤ upper``, so that is 0): each inner step
    solves for the free variables and moves towards that solution until a bound blocks, then
    fixes the blocking variable; an outer step frees the bound variable whose KKT multiplier
    has the wrong sign. Exact up to rounding (tests compare with SciPy's ``lsq_linear``) and
    ~10× faster than it on these 6×6 problems (~60 µs vs ~0.7 ms on captured teleop ticks). A
    bound is active on ~8 % of teleop ticks (the first ticks, near the wrist singularity of
    q0). Swap solvers by passing ``bounded_solver=`` to
    :class:`MicoArm` (e.g. :func:`scipy_bounded_lstsq`).

    Args:
        jacobian: ``(m, n)`` matrix (the ``(6, 6)`` EE Jacobian).
        twist: ``(m,)`` desired twist.
        lower: ``(n,)`` lower bounds.
        upper: ``(n,)`` upper bounds (``upper ≥ lower``).

    Returns:
        ``(n,)`` joint velocities inside the bounds.
    """
    gram = jacobian.T @ jacobian
    c = jacobian.T @ twist
    n = gram.shape[0]
    lo = lower.tolist()
    hi = upper.tolist()
    x = [min(max(0.0, lo[i]), hi[i]) for i in range(n)]
    state = [0] * n  # -1: fixed at lower, +1: fixed at upper, 0: free
    scale = 1.0 + float(np.abs(c).max())
    for _ in range(4 * n):  # outer iterations (KKT releases); a handful suffice
        for _ in range(n + 1):  # inner: minimise over the free set, keeping feasibility
            free = [i for i in range(n) if state[i] == 0]
            if not free:
                break
            rows = gram[free]
            rhs = c[free]
            fixed = [i for i in range(n) if state[i] != 0]
            if fixed:
                rhs = rhs - rows[:, fixed] @ np.array([x[i] for i in fixed])
            block = rows[:, free]
            _, z, info = _dposv(block, rhs)
            if info != 0:  # singular free block: minimum-norm solution
                z = np.linalg.lstsq(block, rhs, rcond=None)[0]
            z = z.tolist()
            alpha, hit = 1.0, -1
            for j, i in enumerate(free):
                zi = z[j]
                if zi < lo[i]:
                    a = (lo[i] - x[i]) / (zi - x[i])
                elif zi > hi[i]:
                    a = (hi[i] - x[i]) / (zi - x[i])
                else:
                    continue
                if a < alpha:
                    alpha, hit = a, i
            if hit < 0:
                for j, i in enumerate(free):
                    x[i] = z[j]
                break
            for j, i in enumerate(free):
                zj, xj = z[j], x[i]
                xn = xj + alpha * (zj - xj)
                if i == hit:
                    xn, state[i] = (lo[i], -1) if zj < xj else (hi[i], 1)
                elif zj < xj and xn <= lo[i]:
                    xn, state[i] = lo[i], -1
                elif zj > xj and xn >= hi[i]:
                    xn, state[i] = hi[i], 1
                x[i] = xn
        # KKT multipliers of the fixed variables: w = Jᵀ(ξ − Jx) ≤ 0 at lower, ≥ 0 at upper.
        w = (c - gram @ np.array(x)).tolist()
        best, best_i = 1e-13 * scale, -1
        for i in range(n):
            if state[i] == -1 and w[i] > best:
                best, best_i = w[i], i
            elif state[i] == 1 and -w[i] > best:
                best, best_i = -w[i], i
        if best_i < 0:
            break
        state[best_i] = 0
    return np.array(x)


def scipy_bounded_lstsq(
    jacobian: np.ndarray, twist: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """The same problem as :func:`bounded_lstsq` solved by SciPy's ``lsq_linear`` (BVLS).

    Reference implementation (tests) and drop-in alternative; ~0.5-0.7 ms per call.
    """
    from scipy.optimize import lsq_linear

    result = lsq_linear(jacobian, twist, bounds=(lower, upper), method="bvls", tol=1e-14)
    return np.clip(result.x, lower, upper)


BoundedSolver = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class TwistSolution(NamedTuple):
    """Result of :meth:`MicoArm.twist_to_joint_velocity` (`docs/domains.md` §2.3 steps 3-5).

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
    """A kinematic MICO arm in its own PyBullet DIRECT client (`docs/domains.md` §2.2, §2.3, §7).

    The arm state is the 6-vector of arm joint positions ``q`` (fingers stay at 0, never
    commanded, §2.2). PyBullet provides forward kinematics, the Jacobian and self collision;
    its joint state is synchronised lazily from ``q`` before each query. Internally ``q`` is a
    list of floats: the per-tick work is on 6-vectors, where plain floats beat numpy.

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
        # §2.2 values; replaced by the URDF's on connect (identical for the packaged URDF).
        self._set_limits(
            [-CONTINUOUS_LIMIT, -3.8451785, -4.104090] + [-CONTINUOUS_LIMIT] * 3,
            [CONTINUOUS_LIMIT, 0.7035858, 0.95768524] + [CONTINUOUS_LIMIT] * 3,
            [0.84, 0.8425, 0.83, 0.84, 0.84, 0.84],
        )
        self._client: Any = None
        self._pid: int | None = None
        self._synced = False
        self._q: list[float] = []
        self.set_q(q_init)

    # ------------------------------------------------------------------ pickling / client

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in ("_cid", "_body"):
            state.pop(key, None)
        state["_client"] = None
        state["_pid"] = None
        state["_synced"] = False
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def close(self) -> None:
        """Disconnects this process's PyBullet client (a later use connects again)."""
        if self._client is not None and self._pid == _process_id:
            close_client(self._client)
        self._client = None

    def _set_limits(
        self, lower: Sequence[float], upper: Sequence[float], vmax: Sequence[float]
    ) -> None:
        self.q_lower = np.array(lower, dtype=np.float64)
        self.q_upper = np.array(upper, dtype=np.float64)
        self.v_max = np.array(vmax, dtype=np.float64)
        self._lo_clip = [v + _CLIP_EPS for v in lower]
        self._hi_clip = [v - _CLIP_EPS for v in upper]
        # Only joints with real limits can come near them (continuous ones sit at ±1e4).
        self._limited = [i for i in range(6) if upper[i] - lower[i] < CONTINUOUS_LIMIT]
        self._lo_tol = [v + JOINT_LIMIT_TOLERANCE for v in lower]
        self._hi_tol = [v - JOINT_LIMIT_TOLERANCE for v in upper]
        self._vmax = [float(v) for v in vmax]
        self._neg_vmax = [-float(v) for v in vmax]
        self._inv_vmax = [1.0 / v for v in vmax]

    @property
    def client(self) -> Any:
        """The process-local PyBullet DIRECT ``BulletClient`` (created on first access)."""
        if self._client is None or self._pid != _process_id:
            self._connect()
        return self._client

    def _connect(self) -> None:
        client = open_direct_client(self)
        body = client.loadURDF(
            self.urdf,
            basePosition=self.base_position,
            baseOrientation=(0.0, 0.0, 0.0, 1.0),
            useFixedBase=True,
        )
        joints: dict[str, int] = {}
        links: dict[str, int] = {BASE_LINK_NAME: -1}
        movable: list[int] = []
        infos = [client.getJointInfo(body, j) for j in range(client.getNumJoints(body))]
        for j, info in enumerate(infos):
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
            if info[2] != pybullet.JOINT_FIXED:
                movable.append(j)
        self._client, self._cid, self._body, self._pid = client, client._client, body, _process_id
        self.joint_index = joints
        self.link_index = links
        self._arm_joints = [joints[n] for n in ARM_JOINT_NAMES]
        self._finger_joints = [joints[n] for n in FINGER_JOINT_NAMES]
        self._ee = links[EE_LINK_NAME]
        # calculateJacobian takes positions of all movable joints (fingers at 0); these are
        # the columns of the arm joints in its output.
        self._jac_cols = [movable.index(j) for j in self._arm_joints]
        self._jac_first6 = self._jac_cols == list(range(6))
        self._n_movable = len(movable)
        self._zeros = [0.0] * len(movable)
        lower, upper, vmax = [], [], []
        for j in self._arm_joints:
            info = infos[j]
            if info[8] <= info[9]:  # revolute joint with limits
                lower.append(info[8])
                upper.append(info[9])
            else:  # continuous: PyBullet reports lower 0 > upper -1
                lower.append(-CONTINUOUS_LIMIT)
                upper.append(CONTINUOUS_LIMIT)
            vmax.append(info[11])
        self._set_limits(lower, upper, vmax)
        self._collision_pairs = [(links[a], links[b]) for a, b in SELF_COLLISION_PAIRS]
        for j in self._finger_joints:
            client.resetJointState(body, j, 0.0)
        self._synced = False

    def _ensure(self) -> None:
        if self._client is None or self._pid != _process_id:
            self._connect()

    @property
    def body(self) -> int:
        """PyBullet body id of the robot (connects if needed)."""
        self._ensure()
        return self._body

    # ------------------------------------------------------------------ state

    @property
    def q(self) -> np.ndarray:
        """Current arm configuration ``(6,)`` (a copy)."""
        return np.array(self._q)

    @property
    def q_list(self) -> list[float]:
        """Current configuration as the arm's own list of floats, without a copy.

        For per-tick readers (the self-collision schedule): the arm replaces this list when it
        moves or teleports and never changes it in place, so a kept reference stays the
        configuration of its time. Do not modify it.
        """
        return self._q

    def set_q(self, q: Sequence[float]) -> None:
        """Sets the arm configuration (a state write: no clipping, no motion)."""
        values = [float(v) for v in q]
        if len(values) != 6:
            raise ValueError(f"q must have 6 values, got {len(values)}")
        self._q = values
        self._synced = False

    def teleport(self, q: Sequence[float]) -> None:
        """Teleports the arm to ``q`` (collab resets and replanning flips, `docs/domains.md` §4.7)."""
        self.set_q(q)

    def sync(self) -> None:
        """Writes ``q`` into PyBullet's joint state if it changed since the last write (and
        connects if needed); the queries of this class call it themselves."""
        self._sync()

    def _sync(self) -> None:
        if self._client is None or self._pid != _process_id:
            self._connect()
        if not self._synced:
            pybullet.resetJointStatesMultiDof(
                self._body, self._arm_joints, [[v] for v in self._q], physicsClientId=self._cid
            )
            self._synced = True

    # ------------------------------------------------------------------ kinematics

    def ee_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Forward kinematics of the EE frame ``mico_end_effector`` at the current ``q``.

        Returns:
            ``(position (x, y, z), quaternion (x, y, z, w))`` in the world frame (tuples).
        """
        self._sync()
        # Entries 0/1 (link COM frame) are double precision; the EE link has a zero inertial
        # offset, so they equal the link frame (entries 4/5 are rounded to float32).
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
        """EE rotation matrix ``(3, 3)`` (columns: EE axes in the world frame)."""
        return np.array(pybullet.getMatrixFromQuaternion(self.ee_pose()[1])).reshape(3, 3)

    def jacobian(self, q: Sequence[float] | None = None) -> np.ndarray:
        """World-frame EE Jacobian ``(6, 6)``: linear rows stacked on angular rows.

        ``calculateJacobian`` at the EE origin over all movable joints (fingers at 0), keeping
        the 6 arm columns (`docs/domains.md` §2.3 step 2, §7). It matches OpenRAVE's
        ``CalculateJacobian`` / ``CalculateAngularVelocityJacobian`` (world frame; the base has
        identity orientation).

        Args:
            q: Configuration (default: the current one).
        """
        self._ensure()
        qs = self._q if q is None else [float(v) for v in q]
        if self._jac_first6:
            q_all = qs + self._zeros[6:]
        else:
            q_all = list(self._zeros)
            for col, v in zip(self._jac_cols, qs):
                q_all[col] = v
        lin, ang = pybullet.calculateJacobian(
            self._body,
            self._ee,
            (0.0, 0.0, 0.0),
            q_all,
            self._zeros,
            self._zeros,
            physicsClientId=self._cid,
        )
        n = self._n_movable
        jac = np.fromiter(_chain(lin + ang), np.float64, 6 * n).reshape(6, n)
        if self._jac_first6:
            return jac[:, :6]
        return jac[:, self._jac_cols]

    # ------------------------------------------------------------------ twist execution

    def velocity_bounds(self, q: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Joint-velocity box of `docs/domains.md` §2.3 step 3 at ``q`` (default: current).

        ``|q̇_i| ≤ vmax_i``; ``[0, vmax_i]`` when ``q_i ≤ qmin_i + 0.03``; ``[−vmax_i, 0]``
        when ``q_i ≥ qmax_i − 0.03``.
        """
        lower, upper = self._bounds(self._q if q is None else [float(v) for v in q])
        return np.array(lower), np.array(upper)

    def _bounds(self, q: list[float]) -> tuple[list[float], list[float]]:
        lower, upper = self._neg_vmax, self._vmax
        copied = False
        for i in self._limited:
            if q[i] <= self._lo_tol[i]:
                if not copied:
                    lower, upper, copied = list(lower), list(upper), True
                lower[i] = 0.0
            elif q[i] >= self._hi_tol[i]:
                if not copied:
                    lower, upper, copied = list(lower), list(upper), True
                upper[i] = 0.0
        return lower, upper

    def twist_to_joint_velocity(self, twist: Sequence[float]) -> TwistSolution:
        """Joint velocities for a world-frame EE twist (`docs/domains.md` §2.3 steps 2-5).

        Step 3: the exact solution of ``J q̇ = ξ`` (LAPACK ``dgesv``) when it lies inside the
        velocity box, otherwise :attr:`bounded_solver`. Step 4: the achieved twist
        ``ξ_opt = J q̇`` and the joint-limit flag ``‖(ξ_opt/ξ)[0:3]‖ < 0.6``. Step 5: if
        ``max_i |q̇_i|/vmax_i > 0.95``, scale ``q̇`` down to 0.95.

        Args:
            twist: ``[v (3), ω (3)]`` at the EE origin, world frame.
        """
        qd, achieved, limit, bounded = self._solve(twist)
        return TwistSolution(np.array(qd), achieved, limit, bounded)

    def _solve(self, twist: Sequence[float]) -> tuple[list[float], np.ndarray, bool, bool]:
        xi = np.array(twist, dtype=np.float64)
        jac = self.jacobian()
        lower, upper = self._bounds(self._q)
        _, _, sol, info = _dgesv(jac, xi)
        qd = sol.tolist()
        bounded = info != 0
        if not bounded:
            for v, lo, hi in zip(qd, lower, upper):
                if v < lo or v > hi:
                    bounded = True
                    break
        if bounded:
            sol = self.bounded_solver(jac, xi, np.array(lower), np.array(upper))
            qd = sol.tolist()
        achieved = jac @ sol
        # Step 4: element-wise ratio of the translational parts; a zero desired component
        # gives inf / nan in the reference (numpy), which makes the flag False.
        x0, x1, x2 = float(twist[0]), float(twist[1]), float(twist[2])
        if x0 == 0.0 or x1 == 0.0 or x2 == 0.0:
            limit = False
        else:
            a0, a1, a2 = achieved.tolist()[:3]
            limit = math.hypot(a0 / x0, a1 / x1, a2 / x2) < JOINT_LIMIT_RATIO
        # Step 5: velocity scaling.
        ratio = max([abs(v) * iv for v, iv in zip(qd, self._inv_vmax)])
        if ratio > VELOCITY_SCALE:
            s = VELOCITY_SCALE / ratio
            qd = [v * s for v in qd]
        return qd, achieved, bool(limit), bounded

    def integrate(self, qdot: Sequence[float]) -> None:
        """``q ← clip(q + 0.025·q̇, qmin + 1e-8, qmax − 1e-8)`` (`docs/domains.md` §2.3 step 6)."""
        out = []
        for q, v, lo, hi in zip(self._q, qdot, self._lo_clip, self._hi_clip):
            x = q + DT * v
            x = lo if lo > x else x  # max(x, lo) and min(·, hi), spelt out (no calls)
            out.append(hi if hi < x else x)
        self._q = out
        self._synced = False

    def execute_twist(self, twist: Sequence[float]) -> TwistSolution:
        """Solves for the joint velocities of ``twist`` and integrates one servo step (§2.3)."""
        qd, achieved, limit, bounded = self._solve(twist)
        self.integrate(qd)
        return TwistSolution(np.array(qd), achieved, limit, bounded)

    # ------------------------------------------------------------------ self collision

    def self_collision(self) -> bool:
        """True if any pair of :data:`SELF_COLLISION_PAIRS` touches at the current ``q``.

        One ``getClosestPoints(distance=0)`` per pair, stopping at the first contact. The
        expensive call of the collaboration loop (`docs/domains.md` §4.7, §7): ~30 µs per check
        when collision free (14 pairs), versus ~1.4 ms for an unrestricted query.
        """
        self._sync()
        body, cid = self._body, self._cid
        for link_a, link_b in self._collision_pairs:
            if pybullet.getClosestPoints(body, body, 0.0, link_a, link_b, physicsClientId=cid):
                return True
        return False

    def colliding_pairs(self) -> list[tuple[str, str]]:
        """All pairs of :data:`SELF_COLLISION_PAIRS` in contact at ``q`` (diagnostics, tests)."""
        self._sync()
        names = {v: k for k, v in self.link_index.items()}
        return [
            (names[a], names[b])
            for a, b in self._collision_pairs
            if pybullet.getClosestPoints(
                self._body, self._body, 0.0, a, b, physicsClientId=self._cid
            )
        ]
