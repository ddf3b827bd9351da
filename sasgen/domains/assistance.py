"""Shared-autonomy assistance machinery used by both domains (`docs/domains.md` §2.4–§2.7).

Goal target poses, the quaternion distance and the "at goal" test; the Huber cost / value / Q /
action of one target (hindsight optimisation, Javdani et al.); the goal predictor (belief over
goals); the simulated joystick user (UserBot) and its twist; the hindsight-optimisation and
policy-blending twists.

Everything here runs every tick on 2-3 goals, so it works on plain floats and tuples with the
``math`` module (numpy's per-call overhead dominates on 3- and 4-vectors). Conventions:
positions are ``(x, y, z)`` tuples, quaternions ``(x, y, z, w)`` tuples (world frame), twists
``(v_x, v_y, v_z, ω_x, ω_y, ω_z)`` tuples (world frame, at the EE origin).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

from sasgen.config.schemas import Choice

__all__ = [
    "UserCommand",
    "ACTION_APPLY_TIME",
    "GOAL_QUATERNION_FLIPPED",
    "Quat",
    "Twist",
    "Vec3",
    "ZERO_TWIST",
    "GOAL_QUATERNION",
    "GOAL_Z",
    "Goal",
    "GoalPredictor",
    "QUAT_THRESHOLD_COLLAB",
    "QUAT_THRESHOLD_TELEOP",
    "TRANS_THRESHOLD",
    "TargetEvaluation",
    "action_rotation",
    "action_translation",
    "apply_twist",
    "at_goal",
    "blend_twist",
    "check_at_goal",
    "cost_rotation",
    "cost_translation",
    "evaluate_goal",
    "hindsight_twist",
    "make_goal",
    "quat_distance",
    "quat_multiply",
    "select_target",
    "target_action",
    "user_bot",
    "user_command",
    "user_twist",
    "value_rotation",
    "value_translation",
]


class UserCommand(Choice):
    """Order of the simulated user's command clip and z drop (`docs/deviations.md`).

    ``v = 10·(target − p)`` is capped at norm 0.25 either over all three axes before the
    joystick mapping drops z (``clip_3d``: a vertical offset slows the planar motion; the order
    that reproduces the paper's teleoperation results), or after ``v_z := 0`` (``drop_z_first``:
    the released reference code's ``UserBot.get_usr_cmd``).
    """

    clip_3d = "clip_3d"
    drop_z_first = "drop_z_first"

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Twist = tuple[float, float, float, float, float, float]

ZERO_TWIST: Twist = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

# ------------------------------------------------------------------------------ goals (§2.4)

#: Height of every goal object (hard-coded in ``detect_morsel.py``, `docs/domains.md` §2.1).
GOAL_Z = 0.96
#: Goal object rotation R_goal = [[0,0,1],[1,0,0],[0,1,0]] (target pose T1, `docs/domains.md` §2.1).
GOAL_QUATERNION: Quat = (0.5, 0.5, 0.5, 0.5)
#: Rz(π)·R_goal = [[0,0,-1],[-1,0,0],[0,1,0]] (target pose T2, `docs/domains.md` §2.4).
GOAL_QUATERNION_FLIPPED: Quat = (0.5, -0.5, -0.5, 0.5)
#: "At goal" thresholds (`docs/domains.md` §2.4): 1 cm (3-D), π/48 teleop, π/4 collab.
TRANS_THRESHOLD = 0.01
QUAT_THRESHOLD_TELEOP = math.pi / 48
QUAT_THRESHOLD_COLLAB = math.pi / 4

# ------------------------------------------------------------------------------ Huber (§2.5)

TRANS_L = 2.25
TRANS_DELTA = 0.07
TRANS_C = 0.2
TRANS_M = TRANS_L + TRANS_C  # 2.45
TRANS_K = TRANS_L / TRANS_DELTA  # 32.142857
TRANS_S = 0.5 * TRANS_L * TRANS_DELTA  # 0.07875

ROT_L = 0.20
ROT_DELTA = math.pi / 32
ROT_C = 0.01
ROT_W = 0.07
ROT_M = ROT_L + ROT_C  # 0.21
ROT_K = ROT_L / ROT_DELTA  # 2.0371833
ROT_S = 0.5 * ROT_L * ROT_DELTA  # 0.0098175

ROBOT_TRANS_MULT = 40.0  # ρ_t
ROBOT_ROT_MULT = 0.05  # ρ_r
#: τ, ``ACTION_APPLY_TIME``: the user action is applied for τ seconds in Q (§2.5).
ACTION_APPLY_TIME = 0.1
#: Below this distance the translational action is scaled down linearly (§2.5).
TRANS_SLOWDOWN_DIST = 0.02
#: Below this angle the rotational action is scaled down linearly (§2.5).
ROT_SLOWDOWN_ANGLE = math.pi / 12
#: Rotation part of a twist below this norm is ignored by ``apply_twist`` (§2.5).
MIN_ROTATION_NORM = 1e-3

# ------------------------------------------------------------------------------ belief (§2.6)

BELIEF_MAX = 0.99

# ------------------------------------------------------------------------------ user (§2.7)

USER_GAIN = 10.0
USER_MAX_NORM = 0.25
USER_TRANSLATION_WEIGHT = 0.2

# ------------------------------------------------------------------------------ blending (§3.3)

BLEND_PROB_DIFF = 0.4


# ============================================================================== quaternions


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a ⊗ b`` of ``(x, y, z, w)`` quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_distance(q1: Sequence[float], q2: Sequence[float]) -> float:
    """Rotation angle between two unit quaternions (`docs/domains.md` §2.4).

    ``w = (q2 ⊗ q1⁻¹).w`` (= ``q1·q2`` for unit quaternions), clipped to
    ``[−0.999999, 0.9999999]`` (the asymmetric clip of the reference), ``φ = 2·acos(w)``,
    ``θ = min(φ, 2π − φ)``. Invariant to the q/−q sign ambiguity except within the clip.
    """
    w = q1[0] * q2[0] + q1[1] * q2[1] + q1[2] * q2[2] + q1[3] * q2[3]
    if w < -0.999999:
        w = -0.999999
    elif w > 0.9999999:
        w = 0.9999999
    phi = 2.0 * math.acos(w)
    return min(phi, 2.0 * math.pi - phi)


@dataclasses.dataclass(frozen=True)
class Goal:
    """A goal object and its two target EE poses (`docs/domains.md` §2.4).

    Attributes:
        position: Goal (= both targets') position ``(x, y, z)``.
        quaternions: Target orientations ``(T1, T2)``: ``R_goal`` and ``Rz(π)·R_goal``.
    """

    position: Vec3
    quaternions: tuple[Quat, ...] = (GOAL_QUATERNION, GOAL_QUATERNION_FLIPPED)


def make_goal(x: float, y: float, z: float = GOAL_Z) -> Goal:
    """Goal at ``(x, y, z)`` with the target poses T1 and T2 (`docs/domains.md` §2.4)."""
    return Goal(position=(float(x), float(y), float(z)))


def at_goal(
    position: Sequence[float],
    quaternion: Sequence[float],
    goal: Goal,
    quat_threshold: float,
    trans_threshold: float = TRANS_THRESHOLD,
) -> bool:
    """True if the pose is within 1 cm (3-D) and ``quat_threshold`` of either target (§2.4)."""
    gx, gy, gz = goal.position
    dist = math.sqrt((gx - position[0]) ** 2 + (gy - position[1]) ** 2 + (gz - position[2]) ** 2)
    if not dist < trans_threshold:
        return False
    return any(quat_distance(quaternion, q_t) < quat_threshold for q_t in goal.quaternions)


def check_at_goal(
    position: Sequence[float],
    quaternion: Sequence[float],
    goals: Sequence[Goal],
    quat_threshold: float,
) -> int | None:
    """Index of the first goal (in index order) the pose is at, else None (AP, §2.4)."""
    for i, goal in enumerate(goals):
        if at_goal(position, quaternion, goal, quat_threshold):
            return i
    return None


# ============================================================================== Huber (§2.5)


def value_translation(d: float) -> float:
    """V_t(d): ½K_t d² + c_t d if d ≤ δ_t, else M_t d − S_t (`docs/domains.md` §2.5)."""
    if d <= TRANS_DELTA:
        return 0.5 * TRANS_K * d * d + TRANS_C * d
    return TRANS_M * d - TRANS_S


def cost_translation(d: float) -> float:
    """C_t(d): τ·M_t if d > δ_t, else τ·(K_t d + c_t) (`docs/domains.md` §2.5)."""
    if d > TRANS_DELTA:
        return ACTION_APPLY_TIME * TRANS_M
    return ACTION_APPLY_TIME * (TRANS_K * d + TRANS_C)


def value_rotation(theta: float) -> float:
    """V_r(θ): w_r(½K_r θ² + c_r θ) if θ ≤ δ_r, else w_r(M_r θ − S_r) (`docs/domains.md` §2.5)."""
    if theta <= ROT_DELTA:
        return ROT_W * (0.5 * ROT_K * theta * theta + ROT_C * theta)
    return ROT_W * (ROT_M * theta - ROT_S)


def cost_rotation(theta: float) -> float:
    """C_r(θ): τ·w_r·M_r if θ > δ_r, else τ·w_r(K_r θ + c_r) (`docs/domains.md` §2.5)."""
    if theta > ROT_DELTA:
        return ACTION_APPLY_TIME * ROT_W * ROT_M
    return ACTION_APPLY_TIME * ROT_W * (ROT_K * theta + ROT_C)


def action_translation(p_eval: Sequence[float], p_target: Sequence[float]) -> Vec3:
    """Translational action ``a_v = −∇V_t / ρ_t`` at ``p_eval`` (`docs/domains.md` §2.5).

    ``g = M_t Δ/D`` if ``D > δ_t`` else ``c_t Δ/D + K_t Δ``; scaled by ``D/0.02`` below 2 cm.
    Far from the target the speed is ``2.45/40 = 0.06125`` m/s. At ``D = 0`` the action is 0
    (the reference would produce nan there; the case never occurs in practice).
    """
    dx = p_eval[0] - p_target[0]
    dy = p_eval[1] - p_target[1]
    dz = p_eval[2] - p_target[2]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dist == 0.0:
        return (0.0, 0.0, 0.0)
    if dist > TRANS_DELTA:
        s = TRANS_M / dist
    else:
        s = TRANS_C / dist + TRANS_K
    if dist < TRANS_SLOWDOWN_DIST:
        s *= dist / TRANS_SLOWDOWN_DIST
    s = -s / ROBOT_TRANS_MULT
    return (s * dx, s * dy, s * dz)


def action_rotation(q_eval: Sequence[float], q_target: Sequence[float], theta: float) -> Vec3:
    """Rotational action ``a_ω`` towards ``q_target`` about the shortest axis (§2.5).

    ``qb = q_target ⊗ q_eval⁻¹``, ``n = vec(qb)/‖vec(qb)‖``, ``m = M_r`` if ``θ > δ_r`` else
    ``c_r + K_r θ``, ``h = n·w_r·m/ρ_r``, negated if ``q_target·q_eval > 0``, scaled by
    ``θ/(π/12)`` below 15°; ``a_ω = −h``. Far: ``0.07·0.21/0.05 = 0.294`` rad/s. When the
    orientations coincide (``vec(qb) = 0``) the action is 0 (nan in the reference).

    Args:
        q_eval: Orientation where the gradient is evaluated.
        q_target: Target orientation.
        theta: Angle used for the magnitude (``quat_distance(q_eval, q_target)``).
    """
    # qb = q_target ⊗ conj(q_eval)
    tx, ty, tz, tw = q_target[0], q_target[1], q_target[2], q_target[3]
    ex, ey, ez, ew = -q_eval[0], -q_eval[1], -q_eval[2], q_eval[3]
    bx = tw * ex + tx * ew + ty * ez - tz * ey
    by = tw * ey - tx * ez + ty * ew + tz * ex
    bz = tw * ez + tx * ey - ty * ex + tz * ew
    norm = math.sqrt(bx * bx + by * by + bz * bz)
    if norm == 0.0:
        return (0.0, 0.0, 0.0)
    m = ROT_M if theta > ROT_DELTA else ROT_C + ROT_K * theta
    s = ROT_W * m / ROBOT_ROT_MULT / norm  # h = s·vec(qb)
    dot = tx * q_eval[0] + ty * q_eval[1] + tz * q_eval[2] + tw * q_eval[3]
    if dot > 0.0:
        s = -s
    if theta < ROT_SLOWDOWN_ANGLE:
        s *= theta / ROT_SLOWDOWN_ANGLE
    return (-s * bx, -s * by, -s * bz)


def target_action(
    p_eval: Sequence[float],
    q_eval: Sequence[float],
    p_target: Sequence[float],
    q_target: Sequence[float],
    theta: float | None = None,
) -> Twist:
    """Full 6-D action ``−∂Q`` of one target at ``(p_eval, q_eval)`` (`docs/domains.md` §2.5)."""
    if theta is None:
        theta = quat_distance(q_eval, q_target)
    vx, vy, vz = action_translation(p_eval, p_target)
    wx, wy, wz = action_rotation(q_eval, q_target, theta)
    return (vx, vy, vz, wx, wy, wz)


def apply_twist(
    position: Sequence[float],
    quaternion: Sequence[float],
    twist: Sequence[float],
    dt: float = ACTION_APPLY_TIME,
) -> tuple[Vec3, Quat]:
    """``ApplyTwistToTransform``: pose after applying a world-frame twist for ``dt`` (§2.5).

    ``p′ = p + dt·v``; ``R′ = Rot(dt‖ω‖, ω/‖ω‖)·R`` if ``‖ω‖ > 1e-3``, else ``R′ = R``.
    """
    p2 = (
        position[0] + dt * twist[0],
        position[1] + dt * twist[1],
        position[2] + dt * twist[2],
    )
    wx, wy, wz = twist[3], twist[4], twist[5]
    w_norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w_norm <= MIN_ROTATION_NORM:
        return p2, (quaternion[0], quaternion[1], quaternion[2], quaternion[3])
    half = 0.5 * dt * w_norm
    s = math.sin(half) / w_norm
    rot = (s * wx, s * wy, s * wz, math.cos(half))
    return p2, quat_multiply(rot, tuple(quaternion))


# ============================================================================== per goal


class TargetEvaluation(NamedTuple):
    """Value, Q-value and action of a goal's min-value target (AP1G, `docs/domains.md` §2.5).

    Attributes:
        value: V of the chosen target at the current pose.
        q_value: Q after the observed user action.
        action: 6-D action twist of the chosen target.
        target: Index of the chosen target (0 = T1, 1 = T2).
    """

    value: float
    q_value: float
    action: Twist
    target: int


def select_target(
    position: Sequence[float], quaternion: Sequence[float], goal: Goal
) -> tuple[int, float, float, float]:
    """Target of ``goal`` with minimal value V at the pose (ties → first, §2.5).

    Returns:
        ``(target index, V, distance d, angle θ)``.
    """
    gx, gy, gz = goal.position
    d = math.sqrt((position[0] - gx) ** 2 + (position[1] - gy) ** 2 + (position[2] - gz) ** 2)
    v_t = value_translation(d)
    best = -1
    best_v = math.inf
    best_theta = 0.0
    for i, q_t in enumerate(goal.quaternions):
        theta = quat_distance(quaternion, q_t)
        v = v_t + value_rotation(theta)
        if v < best_v:
            best, best_v, best_theta = i, v, theta
    return best, best_v, d, best_theta


def evaluate_goal(
    position: Sequence[float],
    quaternion: Sequence[float],
    user_action: Sequence[float],
    goal: Goal,
    *,
    act_after_user: bool,
) -> TargetEvaluation:
    """V, Q and action of one goal for a robot (or human) pose and a user twist (§2.5).

    The target is the min-V one at the current pose (:func:`select_target`).
    ``Q = C_t(d) + V_t(d′) + C_r(θ) + V_r(θ′)`` with ``(d′, θ′)`` after applying
    ``user_action`` for τ (:func:`apply_twist`; a rotation-free user twist keeps θ′ = θ). The
    per-tick hot path: plain floats and tuples only.

    Args:
        position: Current pose position.
        quaternion: Current pose orientation.
        user_action: The user's twist ``u`` (6 values).
        goal: The goal.
        act_after_user: Evaluate the action gradient at the pose after the user action
            (teleop) instead of at the current pose (collab), `docs/domains.md` §2.5.
    """
    index, value, d, theta = select_target(position, quaternion, goal)
    q_t = goal.quaternions[index]
    p_t = goal.position
    tau = ACTION_APPLY_TIME
    p2 = (
        position[0] + tau * user_action[0],
        position[1] + tau * user_action[1],
        position[2] + tau * user_action[2],
    )
    wx, wy, wz = user_action[3], user_action[4], user_action[5]
    if wx * wx + wy * wy + wz * wz > MIN_ROTATION_NORM * MIN_ROTATION_NORM:
        _, q2 = apply_twist(position, quaternion, user_action, tau)
        theta2 = quat_distance(q2, q_t)
    else:  # the user never rotates (§2.5): θ′ = θ
        q2 = quaternion
        theta2 = theta
    d2 = math.sqrt((p2[0] - p_t[0]) ** 2 + (p2[1] - p_t[1]) ** 2 + (p2[2] - p_t[2]) ** 2)
    q_value = (
        cost_translation(d) + value_translation(d2) + cost_rotation(theta) + value_rotation(theta2)
    )
    if act_after_user:
        vx, vy, vz = action_translation(p2, p_t)
        ax, ay, az = action_rotation(q2, q_t, theta2)
    else:
        vx, vy, vz = action_translation(position, p_t)
        ax, ay, az = action_rotation(quaternion, q_t, theta)
    return TargetEvaluation(value, q_value, (vx, vy, vz, ax, ay, az), index)


# ============================================================================== belief (§2.6)


class GoalPredictor:
    """Belief over goals updated with ``exp(−(Q − V))`` and clipped at 0.99 (§2.6).

    Kept in log space; no temperature (β = 1), no minimum clip.

    The step is a pure function of ``(log b, Q, V)``, so its last inputs and result are kept:
    a step whose inputs equal the last step's returns that step's result without recomputing
    it (the same floats). That is most steps of a collaboration episode: while the hand stands
    still (waiting, working, resetting) Q and V repeat, and the clipped belief reaches a fixed
    point (``log b`` out = ``log b`` in) after a few steps.

    Attributes:
        n_goals: Number of goals.
        log_probs: Current log-belief (list of floats).
    """

    def __init__(self, *, n_goals: int) -> None:
        if n_goals < 1:
            raise ValueError("n_goals must be >= 1")
        self.n_goals = n_goals
        self.log_probs: list[float] = []
        # (log b, Q, V) of the last step as tuples, and its resulting (log b, b).
        self._last: tuple[tuple[float, ...], ...] | None = None
        self._last_out: tuple[tuple[float, ...], list[float]] | None = None
        self.reset()

    def reset(self) -> None:
        """Uniform belief ``log b_g = log(1/N)``."""
        self.log_probs = [-math.log(self.n_goals)] * self.n_goals
        self._probs = [1.0 / self.n_goals] * self.n_goals

    @property
    def probs(self) -> list[float]:
        """Belief ``b`` (a new list of floats summing to 1)."""
        return list(self._probs)

    def update(self, q_values: Sequence[float], values: Sequence[float]) -> None:
        """One belief step: ``log b ← log b − (Q − V)``, normalise, clip the max at 0.99.

        Skipped entirely if any Q or V is nan (`docs/domains.md` §2.6). Clip: if
        ``b_max > 0.99`` every other goal gets ``(b_max − 0.99)/(N − 1)`` and ``b_max := 0.99``
        (done on the probabilities, then back to log space).
        """
        n = self.n_goals
        if len(q_values) != n or len(values) != n:
            raise ValueError(f"expected {n} Q-values and {n} values")
        inputs = (tuple(self.log_probs), tuple(q_values), tuple(values))
        if inputs == self._last:  # the last step again: its result (class docstring)
            out_logs, out_probs = self._last_out
            self.log_probs = list(out_logs)
            self._probs = out_probs
            return
        logs = [lp - (qv - v) for lp, qv, v in zip(self.log_probs, q_values, values)]
        top = max(logs)
        if top != top or any(x != x for x in logs):  # nan in Q or V: no update
            return
        exps = [math.exp(x - top) for x in logs]
        total = sum(exps)
        probs = [e / total for e in exps]
        lse = top + math.log(total)
        logs = [x - lse for x in logs]
        i_max = max(range(n), key=probs.__getitem__)  # first maximum
        if probs[i_max] > BELIEF_MAX and n > 1:
            share = (probs[i_max] - BELIEF_MAX) / (n - 1)
            probs = [BELIEF_MAX if i == i_max else b + share for i, b in enumerate(probs)]
            logs = [math.log(b) for b in probs]
        self.log_probs = logs
        self._probs = probs
        self._last, self._last_out = inputs, (tuple(logs), probs)


# ============================================================================== user (§2.7)


def user_bot(position: Sequence[float], target: Sequence[float], *, clip_3d: bool = False) -> Vec3:
    """UserBot joystick command towards ``target`` (paper App. D.1; `docs/domains.md` §2.7).

    ``v = 10·(target − p)``, capped at norm 0.25 (joystick units), with ``v_z = 0`` in the result.
    The released reference code drops z first and caps the planar norm (``clip_3d=False``, the
    default; the target's z is ignored). With ``clip_3d=True`` the cap applies to the 3-D ``v``
    (``target`` then needs its z), so a vertical offset slows the planar motion; that order
    reproduces the paper's published teleoperation results (README, "Deviations").
    """
    return user_command(position, target, clip_3d=clip_3d)[0]


def user_command(
    position: Sequence[float], target: Sequence[float], *, clip_3d: bool
) -> tuple[Vec3, float]:
    """:func:`user_bot` and the norm of the capped command that the waypoint-advance test reads.

    Returns:
        ``(v, ‖v‖)``: the command with ``v_z = 0``, and the norm of the capped command in the
        order's own space (3-D for ``clip_3d``, planar otherwise).
    """
    vx = USER_GAIN * (target[0] - position[0])
    vy = USER_GAIN * (target[1] - position[1])
    if clip_3d:
        vz = USER_GAIN * (target[2] - position[2])
        norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    else:
        norm = math.sqrt(vx * vx + vy * vy)
    if norm > USER_MAX_NORM:
        s = USER_MAX_NORM / norm
        vx *= s
        vy *= s
        norm = USER_MAX_NORM
    return (vx, vy, 0.0), norm


def user_twist(command: Sequence[float]) -> Twist:
    """Direct-teleop twist ``u = [0.2 v_x, 0.2 v_y, 0, 0, 0, 0]`` (mode 0, `docs/domains.md` §2.7)."""
    return (
        USER_TRANSLATION_WEIGHT * command[0],
        USER_TRANSLATION_WEIGHT * command[1],
        0.0,
        0.0,
        0.0,
        0.0,
    )


# ============================================================================== twists (§3.3)


def hindsight_twist(
    actions: Sequence[Sequence[float]], probs: Sequence[float], user_action: Sequence[float]
) -> Twist:
    """``ξ = Σ_g b_g a_g / Σ_g b_g + u`` (hindsight optimisation, `docs/domains.md` §3.3)."""
    inv = 1.0 / sum(probs)
    o0, o1, o2, o3, o4, o5 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for b, a in zip(probs, actions):
        o0 += b * a[0]
        o1 += b * a[1]
        o2 += b * a[2]
        o3 += b * a[3]
        o4 += b * a[4]
        o5 += b * a[5]
    u = user_action
    return (
        o0 * inv + u[0],
        o1 * inv + u[1],
        o2 * inv + u[2],
        o3 * inv + u[3],
        o4 * inv + u[4],
        o5 * inv + u[5],
    )


def blend_twist(
    actions: Sequence[Sequence[float]], probs: Sequence[float], user_action: Sequence[float]
) -> Twist:
    """Policy blending, ``blend_level = aggressive`` (AAP ``get_blend_action``, §3.3).

    If the two largest beliefs differ by more than 0.4: ``ξ = a_{argmax b} + u``; otherwise
    ``ξ = u`` (pure direct teleop).
    """
    order = sorted(range(len(probs)), key=lambda i: -probs[i])  # stable: ties → lower index
    second = probs[order[1]] if len(order) > 1 else 0.0
    if probs[order[0]] - second > BLEND_PROB_DIFF:
        a = actions[order[0]]
        return tuple(a[k] + user_action[k] for k in range(6))  # type: ignore[return-value]
    return tuple(float(u) for u in user_action)  # type: ignore[return-value]
