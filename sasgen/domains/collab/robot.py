"""Collaboration robot: goal-set policy with a human-goal belief, and its state machine.

Policy (AP, AP1T, HAP, AAP; `docs/domains.md` §4.6, paper App. E.1.2):

* The belief over the human's goal is updated each tick from *human* values (the hand pose and
  its action ``u = 0.2·v``): for goal g with the hand's min-value target,
  ``V_h = V_t(d) + V_r(θ)`` and ``Q_h = C_t(d) + V_t(d′) + C_r(θ) + V_r(θ)``,
  ``d′ = ‖p_h + τ·u − p_g‖`` (§2.5, §2.6).
* Goal-to-go mapping F: for each candidate human goal i, the robot's feasible set is
  ``{j ≠ i, j not visited by the robot}``; F(i) is its goal of minimal *robot* value (the min-value
  target's Huber value at the EE pose; ties → lower index); an empty set gives F(i) = i if i is
  unvisited, else −1. Goals the human has finished are not excluded (§6 item 11).
* Twist ``ξ = Σ_i b_i·a_{F(i)} / Σ_i b_i`` (F(i) = −1 adds 0 but still counts in the
  denominator), actions evaluated at the current EE pose, no user twist. (The appendix weight
  formula is mis-stated, §6 item 10.)
* At goal: the first goal within 1 cm / π/4 counts only if it is F(argmax b) for the belief used
  by the last action; it is then added to the visited set.

State machine (RSM, §4.7): ``MOVE`` → ``WAITING`` → ``WORK`` (120 + 1 ticks) → ``RESET``
(120 + 1 ticks) → ``MOVE`` with ``can_move = False`` (the "synchrony hack": the robot then idles,
belief reset every tick, until a tick with ``robot_inference_on``) …, ``DONE`` after 3 goals;
``REPLAN`` (120 + 1 ticks) after a joint-limit or self-collision event.
"""

from __future__ import annotations

import enum
import math
from typing import Sequence

from sasgen.domains import assistance as A
from sasgen.domains.collab.human import Status

__all__ = [
    "ROBOT_WORK_TICKS",
    "ROBOT_RESET_TICKS",
    "ROBOT_REPLAN_TICKS",
    "RobotState",
    "CollabPolicy",
    "CollabRobot",
]

ROBOT_WORK_TICKS = 120  # 3 s
ROBOT_RESET_TICKS = 120  # 3 s
ROBOT_REPLAN_TICKS = 120  # 3 s

_ZERO_TWIST = A.ZERO_TWIST


class RobotState(enum.IntEnum):
    """Robot state codes (also recorded per tick)."""

    MOVE = 0
    WAITING = 1
    WORK = 2
    RESET = 3
    REPLAN = 4
    DONE = 5


class CollabPolicy:
    """Belief, goal-to-go mapping and twist of the collaboration robot (§4.6).

    Args:
        goals: The goals (index order = the human's visiting order).
        human_quaternion: The hand's (constant) orientation.

    Attributes:
        predictor: The goal predictor (belief over the human's goal).
        visited: Goals the robot has stopped at (never cleared within an episode).
    """

    def __init__(
        self, *, goals: Sequence[A.Goal], human_quaternion: Sequence[float] = A.GOAL_QUATERNION
    ) -> None:
        self.goals = list(goals)
        self.n_goals = len(self.goals)
        self.predictor = A.GoalPredictor(n_goals=self.n_goals)
        self.visited: list[int] = []
        self._goal_pos = [g.position for g in self.goals]
        # The hand never rotates, so its min-human-value target (the orientation term decides:
        # the translation term is shared by both targets) and θ are constant per goal.
        self._human_rot_v: list[float] = []
        self._human_rot_c: list[float] = []
        for goal in self.goals:
            thetas = [A.quat_distance(human_quaternion, q_t) for q_t in goal.quaternions]
            vals = [A.value_rotation(t) for t in thetas]
            k = vals.index(min(vals))
            self._human_rot_v.append(vals[k])
            self._human_rot_c.append(A.cost_rotation(thetas[k]))
        self._belief_key: tuple[float, ...] | None = None
        self._belief_qv: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())
        self._valid: dict[tuple[int, ...], list[list[int]]] = {}
        self._ee: tuple[Sequence[float], Sequence[float]] | None = None
        self._robot_eval: list[tuple[int, float, float]] | None = None
        self._actions: list[A.Twist | None] = [None] * self.n_goals
        self._mapping: list[int] | None = None
        self._probs_used: list[float] | None = None
        self._mapping_used: list[int] | None = None

    # ------------------------------------------------------------------ belief

    def reset(self) -> None:
        """Belief back to uniform, mapping cleared (RSM policy reset)."""
        self.predictor.reset()
        self._mapping = None

    def update_belief(self, p_h: Sequence[float], u: Sequence[float]) -> None:
        """Belief step with the human values of pose ``p_h`` and action ``u`` (§2.6, §4.6)."""
        key = (p_h[0], p_h[1], p_h[2], u[0], u[1], u[2])
        if key == self._belief_key:  # static human (working / waiting / resetting): same Q, V
            self.predictor.update(*self._belief_qv)
            return
        tau = A.ACTION_APPLY_TIME
        x, y, z = p_h[0], p_h[1], p_h[2]
        x2, y2, z2 = x + tau * u[0], y + tau * u[1], z + tau * u[2]
        q_values, values = [], []
        for (gx, gy, gz), vr, cr in zip(self._goal_pos, self._human_rot_v, self._human_rot_c):
            d = math.sqrt((x - gx) ** 2 + (y - gy) ** 2 + (z - gz) ** 2)
            d2 = math.sqrt((x2 - gx) ** 2 + (y2 - gy) ** 2 + (z2 - gz) ** 2)
            values.append(A.value_translation(d) + vr)
            q_values.append(A.cost_translation(d) + A.value_translation(d2) + cr + vr)
        self._belief_key, self._belief_qv = key, (tuple(q_values), tuple(values))
        self.predictor.update(*self._belief_qv)

    @property
    def probs(self) -> list[float]:
        return self.predictor.probs

    # ------------------------------------------------------------------ robot side

    def set_robot_pose(self, position: Sequence[float], quaternion: Sequence[float]) -> None:
        """The robot EE pose of this tick (F and the actions are evaluated lazily at it)."""
        self._ee = (position, quaternion)
        self._robot_eval = None
        self._actions = [None] * self.n_goals
        self._mapping = None

    def _robot_values(self) -> list[tuple[int, float, float]]:
        """Per goal: (min-robot-value target, its value V, its angle θ) at the EE pose."""
        if self._robot_eval is None:
            p, q = self._ee
            out = []
            for goal in self.goals:
                k, value, _, theta = A.select_target(p, q, goal)
                out.append((k, value, theta))
            self._robot_eval = out
        return self._robot_eval

    def _action_of(self, j: int) -> A.Twist:
        """Action of goal j's min-value target at the current EE pose (lazy, §2.5)."""
        a = self._actions[j]
        if a is None:
            k, _, theta = self._robot_values()[j]
            p, q = self._ee
            goal = self.goals[j]
            a = self._actions[j] = A.target_action(p, q, goal.position, goal.quaternions[k], theta)
        return a

    def mapping(self) -> list[int]:
        """Goal-to-go F(i) for each candidate human goal i (−1: nothing left), §4.6."""
        if self._mapping is None:
            values = [v for _, v, _ in self._robot_values()]
            out = []
            for i, valid in enumerate(self._feasible_sets()):
                if valid:
                    out.append(min(valid, key=values.__getitem__))  # ties → lower index
                else:
                    out.append(i if i not in self.visited else -1)
            self._mapping = out
        return self._mapping

    def _feasible_sets(self) -> list[list[int]]:
        """``{j ≠ i, j not visited}`` per candidate human goal i (cached per visited set)."""
        key = tuple(self.visited)
        sets = self._valid.get(key)
        if sets is None:
            visited = set(key)
            sets = [
                [j for j in range(self.n_goals) if j != i and j not in visited]
                for i in range(self.n_goals)
            ]
            self._valid[key] = sets
        return sets

    def action(self) -> A.Twist:
        """``ξ = Σ_i b_i·a_{F(i)} / Σ_i b_i`` at the current EE pose (no user twist)."""
        mapping = self.mapping()
        probs = self.predictor.probs
        self._probs_used, self._mapping_used = probs, mapping
        total = sum(probs)
        out = _ZERO_TWIST
        for b, j in zip(probs, mapping):
            if j < 0:
                continue
            a = self._action_of(j)  # only goals some F(i) maps to are evaluated
            w = b / total
            out = tuple([o + w * ak for o, ak in zip(out, a)])  # out[k] += w·a[k]
        return out  # type: ignore[return-value]

    def check_at_goal(self) -> int | None:
        """First goal the EE is at (1 cm, π/4), if it is F(argmax b) of the last action."""
        p, q = self._ee
        j = A.check_at_goal(p, q, self.goals, A.QUAT_THRESHOLD_COLLAB)
        if j is None or self._probs_used is None:
            return None
        probs = self._probs_used
        i_max = probs.index(max(probs))
        if self._mapping_used[i_max] != j:
            return None
        self.visited.append(j)
        return j


class CollabRobot:
    """Robot state machine (RSM, `docs/domains.md` §4.7).

    Args:
        policy: The robot policy.
        work_ticks: Work duration (120).
        reset_ticks: Reset duration (120).
        replan_ticks: Replanning duration (120).

    Attributes:
        state: Current :class:`RobotState`.
        can_move: The synchrony flag (True initially; False after each reset until a tick with
            ``robot_inference_on``).
        goals_done: Goals worked on.
        goal: The goal the robot waits at / works on (None otherwise).
    """

    def __init__(
        self,
        *,
        policy: CollabPolicy,
        work_ticks: int = ROBOT_WORK_TICKS,
        reset_ticks: int = ROBOT_RESET_TICKS,
        replan_ticks: int = ROBOT_REPLAN_TICKS,
    ) -> None:
        self.policy = policy
        self.work_ticks = int(work_ticks)
        self.reset_ticks = int(reset_ticks)
        self.replan_ticks = int(replan_ticks)
        self.state = RobotState.MOVE
        self.can_move = True
        self.goals_done = 0
        self.goal: int | None = None
        self._counter = 0

    def tick(self, robot_inference_on: bool) -> tuple[A.Twist | None, Status, int | None]:
        """One step: ``(twist or None, status, goal of the status)``."""
        state = self.state
        if state is RobotState.MOVE:
            if self.can_move:
                xi = self.policy.action()
                j = self.policy.check_at_goal()  # on the start-of-tick pose
                if j is not None:
                    self.state = RobotState.WAITING
                    self.goal = j
                    return None, Status.WAITING, j
                return xi, Status.NONE, None
            self.can_move = robot_inference_on
            self.policy.reset()
            return None, Status.NONE, None
        if state is RobotState.WAITING:
            return None, Status.WAITING, self.goal
        if state is RobotState.WORK:
            if self._counter < self.work_ticks:
                self._counter += 1
                return None, Status.NONE, None
            self._counter = 0
            self.goals_done += 1
            self.policy.reset()
            if self.goals_done == self.policy.n_goals:
                self.state = RobotState.DONE
                return None, Status.DONE, self.goal
            self.state = RobotState.RESET
            return None, Status.RESETTING, self.goal
        if state is RobotState.RESET:
            self.goal = None  # robot_at_goal := None
            self.policy.reset()
            if self._counter < self.reset_ticks:
                self._counter += 1
                return None, Status.NONE, None
            self._counter = 0
            self.can_move = False
            self.state = RobotState.MOVE
            return None, Status.MOVING, None
        if state is RobotState.REPLAN:
            if self._counter < self.replan_ticks:
                self._counter += 1
                return None, Status.NONE, None
            self._counter = 0
            self.state = RobotState.MOVE  # can_move unchanged
            return None, Status.MOVING, None
        return None, Status.NONE, None  # DONE

    def permit(self) -> None:
        """The goal is free: start working (§4.8 step 6)."""
        self.state = RobotState.WORK
        self._counter = 0

    def replan(self) -> None:
        """Enter ``REPLAN`` (after the arbiter teleported the arm to the flipped init, §4.7)."""
        self.state = RobotState.REPLAN
        self._counter = 0
