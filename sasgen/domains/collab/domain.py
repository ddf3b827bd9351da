"""Shared workspace collaboration domain (paper Sec. 5.1, App. D.2; `docs/domains.md` §4).

A human (soft-MDP hand, fixed goal order 0 → 1 → 2) and the MICO robot (goal-set shared
autonomy) each work on all three goals, never on the same goal at once. θ places the goals
(repaired by the MIQP into the two table regions); the objective is the completion time (100 s
cap) or ``100 − T`` for the high-team-performance variant (App. I).

Pipeline of :meth:`CollabDomain.simulate` (`docs/domains.md` §1, §4.1, §4.2):

1. ``θ[0], θ[3], θ[6] := 0``; human search: clip θ[9] to [2.5, 3.5] and θ[10] to [0.5, 2] with
   a penalty (``noisy_human_repair``).
2. MIQP repair of the three goals (failure → failed result with the reason).
3. Human MDP per goal (two goals in one cell / no convergence → failed result), state machines,
   the arbiter loop (:mod:`sasgen.domains.collab.episode`).
4. Objective, final measures (Collaboration I: min goal distance, max wrong-goal probability;
   II: robot path length, total wait time), search measures = final + the three "which region"
   ``scaled_x`` of the repaired goals, ``reg_cost`` = MIQP cost (+ human penalty),
   ``search_objective = objective − reg_coeff·reg_cost``, occupancy grids [human, robot].
"""

from __future__ import annotations

import itertools
import math
import time as _time
from typing import Any

import numpy as np

from sasgen.config import (
    CollabConfig,
    CollabMeasures,
    CollabObjective,
    CollisionSchedule,
    HumanPenalty,
    UserCommand,
)
from sasgen.domains import assistance as A
from sasgen.domains.base import Domain, ScenarioError, ScenarioResult
from sasgen.domains.collab import scenario as S
from sasgen.domains.collab.collision import SelfCollisionMonitor
from sasgen.domains.collab.episode import EpisodeResult, run_episode
from sasgen.domains.collab.human import CollabHuman
from sasgen.domains.collab.mdp import HumanMDP
from sasgen.domains.collab.robot import CollabPolicy, CollabRobot
from sasgen.domains.occupancy import occupancy_grid
from sasgen.domains.robot.kinematics import MicoArm
from sasgen.repair import MIQPRepair, collab_regions

__all__ = ["OCCUPANCY_LO", "OCCUPANCY_HI", "CollabDomain"]

#: Occupancy bounding box, the MDP grid bounds (`docs/domains.md` §4.10).
OCCUPANCY_LO = (0.1, -0.15)
OCCUPANCY_HI = (2.0, 2.0)

_MEASURE_NAMES = {
    CollabMeasures.dist_gp: ("min_goal_distance", "max_wrong_goal_prob"),
    CollabMeasures.path_overlap: ("robot_path_length", "total_wait_time"),
}



def min_goal_distance(goals_xy: np.ndarray) -> float:
    """Min pairwise 2-D goal distance (``calc_distance_between_objects``, §4.9)."""
    return min(
        math.dist(goals_xy[i], goals_xy[j])
        for i, j in itertools.combinations(range(len(goals_xy)), 2)
    )


class CollabDomain(Domain):
    """Shared workspace collaboration, both measure sets and the human-search variant (§4).

    Attributes:
        collab: The :class:`~sasgen.config.CollabConfig` section.
        measures: Which final measures (Collaboration I ``dist_gp`` or II ``path_overlap``).
        objective_kind: ``time`` (T) or ``team_performance`` (``max_time − T``, App. I).
        human_search: 11-D θ with the stochastic human (§4.11).
        reg_coeff: Weight of ``reg_cost`` in the search objective.
        profile_timers: Set to a dict to accumulate the seconds of the two steps before the
            episode ("repair", "mdp"); None (default) = off. The episode's own split is
            measured from outside (``benchmarks/collab_throughput.py`` wraps its steps).
    """

    def __init__(self, *, cfg: Any) -> None:
        """Builds the domain from a :class:`~sasgen.config.DomainConfig` node.

        Args:
            cfg: DomainConfig (DictConfig, dataclass or dict) with a ``collab`` section
                (defaults when null).

        Raises:
            ValueError: Inconsistent solution dimension or unknown option values.
        """
        from sasgen.domains import as_domain_config

        cfg = as_domain_config(cfg)
        ccfg = cfg.collab if cfg.collab is not None else CollabConfig()
        self.collab = ccfg
        self.name = str(cfg.name)
        self.human_search = bool(ccfg.human_search)
        self.solution_dim = int(cfg.solution_dim)
        expected = 11 if self.human_search else 9
        if self.solution_dim != expected:
            raise ValueError(
                f"collab solutions are {expected}-D (human_search={self.human_search}), "
                f"config says {self.solution_dim}"
            )
        self._init_common(cfg)
        self.measures = CollabMeasures(ccfg.measures)
        self.measure_names = _MEASURE_NAMES[self.measures]
        self.objective_kind = CollabObjective(ccfg.objective)
        self.max_time = float(ccfg.max_time)
        self.human_vel_coeff = float(ccfg.human_vel_coeff)
        self.softmax_temperature = float(ccfg.softmax_temperature)
        self.self_collision = bool(ccfg.self_collision)
        # Checked when the config is composed; a plain-dict config (a worker's) converts here.
        self.collision_schedule = CollisionSchedule(ccfg.collision_schedule).value
        self.human_penalty_reference = HumanPenalty(ccfg.human_penalty) is HumanPenalty.reference
        self.user_command = UserCommand(ccfg.user_command)
        self.regions = collab_regions()
        self.repairer = MIQPRepair(
            regions=self.regions,
            half_size=float(ccfg.repair.half_size),
            time_limit_s=float(ccfg.repair.time_limit_s),
            seed=int(ccfg.repair.seed),
        )
        self.arm = MicoArm()
        self.monitor = SelfCollisionMonitor(
            arm=self.arm, every_tick=self.collision_schedule == "every_tick"
        )
        self.profile_timers: dict[str, float] | None = None

    # ------------------------------------------------------------------ real evaluations

    def simulate(self, solution: np.ndarray, *, seed: int, record: bool = False) -> ScenarioResult:
        """Repairs and simulates one scenario (`docs/domains.md` §4; see the module docstring).

        Args:
            solution: Raw θ, shape ``(solution_dim,)``.
            seed: Seeds the stochastic human of the human-search variant (ignored otherwise:
                the deterministic domain does not use randomness).
            record: Also return per-tick trajectories (``t``, ``robot_ee`` (T, 3), ``human``
                (T, 3), ``robot_state`` / ``human_state`` codes, ``belief``, ``human_goal``,
                ``robot_q``) and ``goals`` (3, 3).
        """
        timers = self.profile_timers
        theta = S.zero_dead(np.asarray(solution, dtype=np.float64).reshape(-1))
        if theta.shape != (self.solution_dim,):
            raise ValueError(
                f"{self.name}: solution must have shape ({self.solution_dim},), got {theta.shape}"
            )
        penalty = 0.0
        temperature, vel_coeff, rng = self.softmax_temperature, self.human_vel_coeff, None
        info: dict[str, Any] = {}
        if self.human_search:
            theta, dst, dv = S.clip_human_params(theta)
            penalty = S.human_penalty(dst, dv, reference=self.human_penalty_reference)
            temperature, vel_coeff = 10.0 ** theta[9], float(theta[10])
            rng = np.random.default_rng(seed)
            info.update(
                human_penalty=penalty, inverse_temperature=temperature, human_vel_coeff=vel_coeff
            )

        repair = self.repairer.repair(S.goal_xy(theta))
        if timers is not None:
            timers["repair"] = timers.get("repair", 0.0) + repair.solve_time_s
        info.update(repair.as_info())
        if not repair.ok:
            return ScenarioResult.failure(
                f"repair failed: {repair.reason}", scenario=theta, info=info
            )
        repaired = theta.copy()
        repaired[list(S.GOAL_X_INDICES)] = repair.positions[:, 0]
        repaired[list(S.GOAL_Y_INDICES)] = repair.positions[:, 1]
        reg_cost = float(repair.cost) + penalty
        goals = [A.make_goal(x, y) for x, y in repair.positions]

        t0 = _time.perf_counter()
        try:
            mdp = HumanMDP(goals=repair.positions, inverse_temperature=temperature)
        except ScenarioError as exc:
            return ScenarioResult.failure(f"scenario error: {exc}", scenario=repaired, info=info)
        finally:
            if timers is not None:
                timers["mdp"] = timers.get("mdp", 0.0) + _time.perf_counter() - t0
        human = CollabHuman(mdp=mdp, goals=goals, vel_coeff=vel_coeff, rng=rng,
                            clip_3d=self.user_command is UserCommand.clip_3d)
        robot = CollabRobot(policy=CollabPolicy(goals=goals))
        episode = run_episode(
            arm=self.arm,
            human=human,
            robot=robot,
            monitor=self.monitor if self.self_collision else None,
            max_time=self.max_time,
            record=record,
        )
        return self._result(episode, repair.positions, repaired, reg_cost, mdp, info, record)

    def _result(
        self,
        ep: EpisodeResult,
        goals_xy: np.ndarray,
        repaired: np.ndarray,
        reg_cost: float,
        mdp: HumanMDP,
        info: dict[str, Any],
        record: bool,
    ) -> ScenarioResult:
        if self.objective_kind is CollabObjective.team_performance:
            objective = self.max_time - ep.time  # App. I: 100 − T
        else:
            objective = ep.time
        total_wait = ep.human_wait + ep.robot_wait
        if self.measures is CollabMeasures.dist_gp:
            measures = np.array([min_goal_distance(goals_xy), ep.max_wrong_goal_prob])
        else:
            measures = np.array([ep.robot_path_length, total_wait])
        extra = S.scaled_x(goals_xy[:, 0])
        occupancy = np.stack(
            [
                occupancy_grid(ep.human_xy, OCCUPANCY_LO, OCCUPANCY_HI),
                occupancy_grid(ep.robot_xy, OCCUPANCY_LO, OCCUPANCY_HI),
            ]
        )
        info.update(
            time=ep.time,
            ticks=ep.ticks,
            timed_out=ep.timed_out,
            human_wait_time=ep.human_wait,
            robot_wait_time=ep.robot_wait,
            total_wait_time=total_wait,
            max_wrong_goal_prob=ep.max_wrong_goal_prob,
            robot_path_length=ep.robot_path_length,
            human_path_length=ep.human_path_length,
            min_goal_distance=min_goal_distance(goals_xy),
            replans=ep.replans_joint_limit + ep.replans_self_collision,
            replans_joint_limit=ep.replans_joint_limit,
            replans_self_collision=ep.replans_self_collision,
            robot_goal_order=list(ep.robot_goal_order),
            goal_regions=self.regions.region_of(goals_xy, tol=1e-6).tolist(),
            vi_iterations=mdp.iterations.tolist(),
            **ep.stats,
        )
        trajectories = None
        if record:
            trajectories = dict(ep.trajectories or {})
            trajectories["goals"] = np.column_stack([goals_xy, np.full(len(goals_xy), A.GOAL_Z)])
        return ScenarioResult(
            ok=True,
            objective=float(objective),
            search_objective=float(objective - self.reg_coeff * reg_cost),
            measures=measures,
            search_measures=np.concatenate([measures, extra]),
            reg_cost=reg_cost,
            occupancy=occupancy,
            scenario=repaired,
            info=info,
            trajectories=trajectories,
        )

    # ------------------------------------------------------------------ sampling / surrogate

    def sample_uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Random solutions, the region chosen per object (see :func:`scenario.sample_solutions`).

        DEVIATION: the reference picks the region bounds per *coordinate* (`docs/domains.md` §6
        item 14); here per *object*, so samples are inside the nominal regions.
        """
        return S.sample_solutions(rng, n, solution_dim=self.solution_dim)

    def surrogate_input(self, solutions):
        """Zeroes the dead entries 0, 3, 6 (torch or numpy), `docs/algorithms.md` §5."""
        return S.zero_dead(solutions)

    def surrogate_regularization(self, solutions):
        """``Σ_i min_r dist²(goal_i, region r)`` (+ ``dst² + dv²`` for human search), §5."""
        reg = S.region_regularization(solutions)
        if self.human_search:
            reg = reg + S.human_regularization(solutions)
        return reg

    def surrogate_extra_measures(self, solutions):
        """``scaled_x`` of the raw goal x per object, ``(B, 3)`` (`docs/algorithms.md` §2.2)."""
        return S.scaled_x(solutions[:, list(S.GOAL_X_INDICES)])
