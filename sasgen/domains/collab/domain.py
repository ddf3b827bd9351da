"""Shared workspace collaboration domain (paper Sec. 5.1, App. D.2; `docs/domains.md` §4).

A human (soft-MDP hand, fixed goal order 0 → 1 → 2) and the MICO robot (goal-set shared
autonomy) each work on all three goals, never on the same goal at once. θ places the goals
(repaired by the MIQP into the two table regions); the objective is the completion time (100 s
cap) or ``100 − T`` for the high-team-performance variant (App. I).

Pipeline of :meth:`CollabDomain.simulate` (`docs/domains.md` §1, §4.1, §4.2):

1. ``θ[0], θ[3], θ[6] := 0``; human search: clip θ[9] to [2.5, 3.5] and θ[10] to [0.5, 2] with
   a penalty (``noisy_human_repair``).
2. MIQP repair of the three goals under a node limit (failure, including the wall-clock safety
   limit, → failed result with the reason; `docs/deviations.md` §15).
3. Human MDP per goal (two goals in one cell / no convergence → failed result), state machines,
   the arbiter loop (:mod:`sasgen.domains.collab.episode`).
4. Objective, final measures (Collaboration I: min goal distance, max wrong-goal probability;
   II: robot path length, total wait time), search measures = final + the three "which region"
   ``scaled_x`` of the repaired goals, ``reg_cost`` = MIQP cost (+ human penalty),
   ``search_objective = objective − reg_coeff·reg_cost``, occupancy grids [human, robot].
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import time as _time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import MISSING

from sasgen.config import Choice, require
from sasgen.domains import assistance as A
from sasgen.domains.assistance import UserCommand
from sasgen.domains.base import (
    Domain,
    DomainSettings,
    EpisodeOutcome,
    Measure,
    Objective,
    Parameter,
    ScenarioError,
    ScenarioResult,
    failed_outcome,
)
from sasgen.domains.collab import scenario as S
from sasgen.domains.collab.collision import SelfCollisionMonitor
from sasgen.domains.collab.episode import EpisodeResult, run_episode
from sasgen.domains.collab.human import CollabHuman
from sasgen.domains.collab.mdp import HumanMDP
from sasgen.domains.collab.robot import CollabPolicy, CollabRobot
from sasgen.domains.occupancy import occupancy_grid
from sasgen.domains.robot.kinematics import MicoArm
from sasgen.domains.workspace import (
    PLACEMENT_REGION_CENTERS,
    PLACEMENT_REGION_HALF,
    placement_regions,
)
from sasgen.repair import MIQPRepair

log = logging.getLogger(__name__)

__all__ = ["OCCUPANCY_LO", "OCCUPANCY_HI", "CollabDomain", "CollabMeasures", "CollabObjective",
           "CollabSettings", "CollisionSchedule", "HumanPenalty", "RepairSettings",
           "SharedGoalCell"]


class CollabMeasures(Choice):
    """Which final measures (``domain.measures``)."""

    dist_gp = "dist_gp"  # Collaboration I: min goal distance x max wrong-goal probability
    path_overlap = "path_overlap"  # Collaboration II: robot path length x total wait time


class CollabObjective(Choice):
    """The objective (``domain.objective``)."""

    time = "time"  # completion time T (failure scenarios)
    team_performance = "team_performance"  # 100 - T (App. I)


class CollisionSchedule(Choice):
    """When the domain queries the arm's self-collision pairs."""

    bounded = "bounded"  # skip link pairs that provably cannot touch (exact, faster)
    every_tick = "every_tick"  # every pair after every executed twist


class SharedGoalCell(Choice):
    """Two repaired goals in one MDP cell (`docs/domains.md` §4.4, surprise 16)."""

    own_goal = "own_goal"  # each goal's grid keeps its own goal cell (the fix; deviations §14)
    error = "error"  # the reference: the later write wins, value iteration fails, an error


class RandomRegion(Choice):
    """How random search and the initial samples pick a goal's region (`docs/deviations.md` §4)."""

    per_object = "per_object"  # one region per goal: every sample inside a region (deviation)
    per_coordinate = "per_coordinate"  # the reference: x and y each pick a region


class HumanPenalty(Choice):
    """Human-search penalty added to the MIQP repair cost (paper App. G.2)."""

    reference = "reference"  # (dst² + dv²)², the released noisy_human_repair (double square)
    single = "single"  # dst² + dv²


@dataclasses.dataclass
class RepairSettings:
    """MIQP scenario repair (App. C, `docs/domains.md` §4.2)."""

    node_limit: int = MISSING  # SCIP limits/nodes: the deterministic work limit
    safety_time_limit_s: float = MISSING  # SCIP limits/time: hitting it fails the scenario
    half_size: float = MISSING
    seed: int = MISSING  # SCIP randomization/randomseedshift (determinism)


@dataclasses.dataclass
class CollabSettings(DomainSettings):
    """Shared workspace collaboration settings (`docs/domains.md` §4): the types; the values
    are in ``conf/domain/collab1.yaml`` (and ``collab2``, ``collab1_human`` on top of it)."""

    measures: CollabMeasures = MISSING
    objective: CollabObjective = MISSING
    human_search: bool = MISSING  # App. G.2: 11-D solutions, stochastic human
    max_time: float = MISSING
    human_vel_coeff: float = MISSING
    softmax_temperature: float = MISSING
    self_collision: bool = MISSING
    collision_schedule: CollisionSchedule = MISSING  # sasgen/domains/collab/collision.py
    human_penalty: HumanPenalty = MISSING
    shared_goal_cell: SharedGoalCell = MISSING
    random_region: RandomRegion = MISSING
    user_command: UserCommand = MISSING
    repair: RepairSettings = dataclasses.field(default_factory=RepairSettings)


#: The animation's viewing direction onto the L of tables (``tabletop.animation.Camera`` fields).
VIEW = {"target": (0.45, 0.3, 0.86), "distance": 1.7, "yaw": 125.0, "pitch": -55.0}

#: Occupancy bounding box, the MDP grid bounds (`docs/domains.md` §4.10).
OCCUPANCY_LO = (0.1, -0.15)
OCCUPANCY_HI = (2.0, 2.0)

_MEASURES = {
    CollabMeasures.dist_gp: (Measure("min_goal_distance", "m", "minimum goal distance"),
                             Measure("max_wrong_goal_prob", "", "max. probability of a wrong goal")),
    CollabMeasures.path_overlap: (Measure("robot_path_length", "m", "robot path length"),
                                  Measure("total_wait_time", "s", "total wait time")),
}


def _theta(human_search: bool) -> tuple[Parameter, ...]:
    """θ = 3 x [dead, x_i, y_i] (+ log10 inverse temperature, speed coefficient), §4.1; the
    nominal bounds of a goal are the hull of the two placement regions."""
    xs = [c[0] for c in PLACEMENT_REGION_CENTERS]
    ys = [c[1] for c in PLACEMENT_REGION_CENTERS]
    hx, hy = PLACEMENT_REGION_HALF
    out = []
    for g in range(3):
        out += [Parameter(f"goal {g + 1} (unused)", 0.0, 0.0, used=False),
                Parameter(f"goal {g + 1} x", min(xs) - hx, max(xs) + hx, "m"),
                Parameter(f"goal {g + 1} y", min(ys) - hy, max(ys) + hy, "m")]
    if human_search:
        out += [Parameter("human inverse temperature (log10)", *S.TEMPERATURE_BOUNDS),
                Parameter("human velocity coefficient", *S.VELOCITY_BOUNDS)]
    return tuple(out)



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

    settings_schema = CollabSettings

    #: Keys added since runs were first recorded, with the values that reproduce the behaviour
    #: before them (:meth:`upgrade_settings`): the reference's shared goal cell and per-object
    #: sampling, which were the only behaviours then.
    ADDED_SETTINGS = {"shared_goal_cell": "error", "random_region": "per_object"}
    #: The repair's node and safety limits for a run recorded with the removed wall-clock
    #: ``repair.time_limit_s`` (`docs/deviations.md` §15): a 2 s solve finishes well within
    #: them, so an old run's repairs are reproduced wherever its own 2 s did not bind.
    LEGACY_REPAIR_LIMITS = {"node_limit": 10000, "safety_time_limit_s": 30.0}

    @classmethod
    def upgrade_settings(cls, values: dict) -> dict:
        """An old run's collaboration settings in today's keys (:meth:`Domain.upgrade_settings`):
        the added keys get their old behaviour, and ``repair.time_limit_s`` (the reference's
        wall-clock limit) gives way to the node limit."""
        values = dict(values)
        for key, old in cls.ADDED_SETTINGS.items():
            values.setdefault(key, old)
        repair = dict(values.get("repair") or {})
        if "time_limit_s" in repair:
            old_limit = repair.pop("time_limit_s")
            for key, limit in cls.LEGACY_REPAIR_LIMITS.items():
                repair.setdefault(key, limit)
            log.warning("domain.repair.time_limit_s=%s is gone (a wall-clock limit made the "
                        "repair depend on the load, docs/deviations.md §15): the repair stops "
                        "at domain.repair.node_limit=%s nodes instead", old_limit,
                        repair["node_limit"])
            values["repair"] = repair
        return values
    occupancy_names = ("human hand", "robot end effector")

    def __init__(self, *, cfg: Any) -> None:
        """Builds the domain from its typed settings (:class:`CollabSettings`, §4).

        Raises:
            ConfigError: On a bad setting, naming its key.
        """
        self._init_common(cfg)
        self.human_search = bool(cfg.human_search)
        self.theta = _theta(self.human_search)
        self.measures = _MEASURES[CollabMeasures(cfg.measures)]
        self.search_measure_names = (*self.measure_names, "region_goal_1", "region_goal_2",
                                     "region_goal_3")
        self.measure_set = CollabMeasures(cfg.measures)
        self.objective_kind = CollabObjective(cfg.objective)
        self.max_time = float(cfg.max_time)
        require(math.isfinite(self.max_time) and self.max_time > 0, "domain.max_time",
                f"must be > 0, got {cfg.max_time}")
        self.human_vel_coeff = float(cfg.human_vel_coeff)
        require(math.isfinite(self.human_vel_coeff) and self.human_vel_coeff > 0,
                "domain.human_vel_coeff", f"must be > 0, got {cfg.human_vel_coeff}")
        self.softmax_temperature = float(cfg.softmax_temperature)
        require(math.isfinite(self.softmax_temperature) and self.softmax_temperature > 0,
                "domain.softmax_temperature", f"must be > 0, got {cfg.softmax_temperature}")
        # The repair's work limit is a node count, not wall time (docs/deviations.md §15).
        n_lim = cfg.repair.node_limit
        require(isinstance(n_lim, int) and not isinstance(n_lim, bool) and n_lim >= 1,
                "domain.repair.node_limit", f"must be a positive integer, got {n_lim!r}")
        t_lim = float(cfg.repair.safety_time_limit_s)
        require(math.isfinite(t_lim) and t_lim > 0, "domain.repair.safety_time_limit_s",
                f"must be > 0, got {cfg.repair.safety_time_limit_s}")
        self.self_collision = bool(cfg.self_collision)
        self.collision_schedule = CollisionSchedule(cfg.collision_schedule).value
        self.human_penalty_reference = HumanPenalty(cfg.human_penalty) is HumanPenalty.reference
        self.user_command = UserCommand(cfg.user_command)
        self.shared_goal_cell = SharedGoalCell(cfg.shared_goal_cell)
        self.random_region = RandomRegion(cfg.random_region).value
        cap = self.max_time
        if self.objective_kind is CollabObjective.team_performance:
            self.objective = Objective(
                name=f"team performance ({cap:g} s − completion time)", unit="s",
                range=(0.0, cap), max_time=cap, label=f"{cap:g} s − team completion time (s)",
                meaning="Higher is a faster team (App. I: scenarios of high team performance).")
        else:
            self.objective = Objective(
                name="team completion time", unit="s", range=(0.0, cap), max_time=cap,
                label=f"team completion time (s; {cap:g} = timed out)",
                meaning=f"Time until the human and the robot have finished all goals; higher "
                        f"is a worse collaboration, {cap:g} s means the episode timed out.")
        repair = cfg.repair
        self.regions = placement_regions()
        self.repairer = MIQPRepair(
            regions=self.regions,
            half_size=float(repair.half_size),
            node_limit=int(n_lim),
            time_limit_s=t_lim,
            seed=int(repair.seed),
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
            if repair.time_limit_hit:  # load-dependent: say so (docs/deviations.md §15)
                log.warning("%s: MIQP repair hit its safety time limit (%s); the scenario "
                            "counts as failed", self.name, repair.reason)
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
            mdp = HumanMDP(goals=repair.positions, inverse_temperature=temperature,
                           shared_goal_cell=self.shared_goal_cell.value)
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
        if self.measure_set is CollabMeasures.dist_gp:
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

        DEVIATION: the reference picks the region bounds per *coordinate* (`docs/deviations.md`
        §4); by default here per *object* (``domain.random_region``), so samples are inside the
        nominal regions.
        """
        return S.sample_solutions(rng, n, solution_dim=self.solution_dim,
                                  region_choice=self.random_region)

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

    # ------------------------------------------------------------------ reading results

    def outcome(self, result: ScenarioResult) -> EpisodeOutcome:
        """Both agents done at T, or timed out; replans, waits and the robot's goal order."""
        cap = self.max_time
        if not result.ok:
            return failed_outcome(result, cap)
        info = dict(result.info or {})
        t = float(info.get("time", result.objective))
        n_sc = int(info.get("replans_self_collision", 0))
        n_jl = int(info.get("replans_joint_limit", 0))
        details = [f"robot self-collision: {n_sc} replan(s)" if n_sc else "no robot self-collision"]
        if n_jl:
            details.append(f"joint-limit replans: {n_jl}")
        if "human_wait_time" in info:
            details.append(f"waiting: human {float(info['human_wait_time']):.2f} s, robot "
                           f"{float(info.get('robot_wait_time', 0.0)):.2f} s")
        if info.get("robot_goal_order"):
            details.append("robot goal order: " + " → ".join(
                f"G{int(g) + 1}" for g in info["robot_goal_order"]))
        if info.get("timed_out", t >= cap):
            return EpisodeOutcome("timed_out", cap, cap,
                                  f"timed out at {cap:g} s: the goals were not all done",
                                  tuple(details))
        return EpisodeOutcome("completed", t, cap, f"both agents done at {t:.2f} s",
                              tuple(details))

    def draw_topdown(self, trajectories: Mapping[str, np.ndarray], path: Path, *, title: str,
                     outcome: str) -> Path:
        """The L of tables from above: both placement regions, goals, robot and human paths."""
        from sasgen.domains.tabletop.layout import PLACEMENT_REGIONS
        from sasgen.domains.tabletop.topdown import plot_topdown

        return plot_topdown(trajectories, path, regions=PLACEMENT_REGIONS, title=title,
                            outcome=outcome)

    def animate(self, trajectories: Mapping[str, np.ndarray], path: Path, *, frames: int,
                fps: int, width: int, height: int, trail: int,
                title: str) -> tuple[Path, bool | None]:
        """The MICO arm and the human hand over the whole L, with the agents' states."""
        from sasgen.domains.tabletop.animation import Camera, render_gif

        return render_gif(trajectories, path, view=Camera(**VIEW), frames=frames, fps=fps, width=width,
                          height=height, trail=trail, title=title, state_text=_state_text)


def _state_text(trajectories: Mapping[str, np.ndarray], i: int) -> str:
    """The robot's and the human's state at tick ``i`` (animation caption)."""
    from sasgen.domains.collab.human import HumanState
    from sasgen.domains.collab.robot import RobotState

    parts = []
    for key, enum, who in (("robot_state", RobotState, "robot"),
                           ("human_state", HumanState, "human")):
        codes = trajectories.get(key)
        if codes is not None:
            parts.append(f"{who}: {enum(int(np.asarray(codes)[i])).name.lower()}")
    return "   ".join(parts)
