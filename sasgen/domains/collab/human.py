"""The simulated human of the collaboration domain: motion and state machine (`docs/domains.md` §4.5).

The human hand is a point at height 0.96 with the constant orientation ``R_goal``; it visits the
goals in the fixed order 0 → 1 → 2, steering each tick to the next waypoint of the MDP policy
(:mod:`sasgen.domains.collab.mdp`) with the UserBot command ``v = 10·Δ`` (‖v‖ ≤ 0.25, z = 0),
moving by ``v·human_vel_coeff·dt``.

State machine (HSM; status per tick):

* ``MOVE`` (initial): ``v`` towards the MDP waypoint; on arrival at the current goal (1 cm 3-D,
  π/4) → ``WAITING`` and status ``WAITING`` on that same tick, still with the arrival-tick ``v``.
* ``WAITING``: status ``WAITING`` until the arbiter calls :meth:`CollabHuman.permit`.
* ``WORK``: 200 ticks (5 s) + 1 transition tick, then ``DONE`` (status ``DONE``) after goal 2,
  else ``RESET`` (status ``RESETTING``).
* ``RESET``: no fixed duration. Stays while ``reset_cond`` is True; the arbiter clears it with
  :meth:`stop_reset` on every tick in which the robot's ``can_move`` is False (documented
  reference behaviour, `docs/domains.md` §6 item 5: the human's reset length is governed by the
  robot). The flag is *sticky*: cleared long before, the reset lasts one tick. Leaving reset:
  ``cur_goal += 1``, ``reset_cond := True``, status ``MOVING``.
* ``DONE``: terminal.
"""

from __future__ import annotations

import enum
from typing import Sequence

import numpy as np

from sasgen.domains import assistance as A
from sasgen.domains.collab.mdp import HumanMDP
from sasgen.domains.robot.kinematics import DT

__all__ = [
    "HUMAN_START",
    "HUMAN_WORK_TICKS",
    "HumanState",
    "Status",
    "CollabHuman",
]

#: Human start (x, y from ``start_human_pos``, z = morsel_height 0.96), `docs/domains.md` §4.3.
HUMAN_START: tuple[float, float, float] = (0.91, 0.05, 0.96)
#: Human work duration in ticks (5 s at 40 Hz), §4.5.
HUMAN_WORK_TICKS = 200


class HumanState(enum.IntEnum):
    """Human state codes (also recorded per tick)."""

    MOVE = 0
    WAITING = 1
    WORK = 2
    RESET = 3
    DONE = 4


class Status(enum.IntEnum):
    """Per-tick status of a state machine (the reference's status strings)."""

    NONE = 0  # ""
    WAITING = 1  # "waiting: g"
    DONE = 2  # "done: g"
    RESETTING = 3  # "resetting: g"
    MOVING = 4  # "moving to goal"


_ZERO = (0.0, 0.0, 0.0)


class CollabHuman:
    """Human motion + state machine (HSM, `docs/domains.md` §4.5).

    Args:
        mdp: Solved human MDP of the scenario's goals.
        goals: The goals (targets for the arrival test).
        vel_coeff: ``human_vel_coeff`` (0.5; θ[10] in the human-search variant).
        rng: Generator of the stochastic policy; None = deterministic argmax policy.
        start: Start position (x, y, z).
        work_ticks: Work duration in ticks.
        clip_3d: Cap the UserBot command in 3-D before dropping z (``user_command=clip_3d``);
            the MDP target sits at the hand's own height, so this changes nothing unless the
            hand leaves z = 0.96.

    Attributes:
        position: Current hand position ``[x, y, z]``.
        quaternion: Constant hand orientation (``R_goal``).
        state: Current :class:`HumanState`.
        cur_goal: Index of the goal the human is heading to / working on.
        reset_cond: The sticky reset flag.
    """

    def __init__(
        self,
        *,
        mdp: HumanMDP,
        goals: Sequence[A.Goal],
        vel_coeff: float = 0.5,
        rng: np.random.Generator | None = None,
        start: Sequence[float] = HUMAN_START,
        work_ticks: int = HUMAN_WORK_TICKS,
        clip_3d: bool = False,
    ) -> None:
        self.mdp = mdp
        self.goals = list(goals)
        self.vel_coeff = float(vel_coeff)
        self.rng = rng
        self.start = tuple(float(v) for v in start)
        self.work_ticks = int(work_ticks)
        self.clip_3d = bool(clip_3d)
        self.quaternion = A.GOAL_QUATERNION
        self.position = list(self.start)
        self.state = HumanState.MOVE
        self.cur_goal = 0
        self.reset_cond = True
        self._counter = 0

    # ------------------------------------------------------------------ arbiter interface

    def tick(self) -> tuple[tuple[float, float, float], Status]:
        """One state-machine step on the current (start-of-tick) pose: ``(v, status)``."""
        state = self.state
        if state is HumanState.MOVE:
            p = self.position
            target = self.mdp.next_location(p, self.cur_goal, self.rng)
            if self.clip_3d:  # the MDP target lies at the goal height (`docs/domains.md` §4.5)
                target = (target[0], target[1], A.GOAL_Z)
            v = A.user_bot(p, target, clip_3d=self.clip_3d)
            if A.at_goal(p, self.quaternion, self.goals[self.cur_goal], A.QUAT_THRESHOLD_COLLAB):
                self.state = HumanState.WAITING
                return v, Status.WAITING  # the arrival-tick command is still returned
            return v, Status.NONE
        if state is HumanState.WAITING:
            return _ZERO, Status.WAITING
        if state is HumanState.WORK:
            if self._counter < self.work_ticks:
                self._counter += 1
                return _ZERO, Status.NONE
            self._counter = 0  # transition tick
            if self.cur_goal == len(self.goals) - 1:
                self.state = HumanState.DONE
                return _ZERO, Status.DONE
            self.state = HumanState.RESET
            return _ZERO, Status.RESETTING
        if state is HumanState.RESET:
            if self.reset_cond:
                return _ZERO, Status.NONE
            self.reset_cond = True
            self.cur_goal += 1
            self.state = HumanState.MOVE
            return _ZERO, Status.MOVING
        return _ZERO, Status.NONE  # DONE

    def permit(self) -> None:
        """The goal is free: start working (`docs/domains.md` §4.8 step 3)."""
        self.state = HumanState.WORK
        self._counter = 0

    def stop_reset(self) -> None:
        """Clears the sticky reset flag (called while the robot cannot move, §4.5)."""
        self.reset_cond = False

    def move(self, v: Sequence[float], dt: float = DT) -> None:
        """``p ← p + v·human_vel_coeff·dt`` from the start-of-tick pose (z unchanged)."""
        k = self.vel_coeff * dt
        p = self.position
        p[0] += v[0] * k
        p[1] += v[1] * k

    def teleport_to_start(self) -> None:
        """Back to the start position ("resetting" / "done", §4.8 step 3)."""
        self.position = list(self.start)
