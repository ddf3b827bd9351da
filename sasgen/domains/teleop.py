"""Shared control teleoperation domain (paper Sec. 5.1, App. D.1; `docs/domains.md` §3).

A simulated joystick user drives the MICO end effector towards goal 0 along 7 waypoints (start,
5 disturbed interior points, goal) while the robot assists with shared autonomy via hindsight
optimisation (or, in the App. G.1 variant, policy blending), believing the user may want goal 0
or goal 1. The scenario θ (9-D) holds both goal positions and the 5 waypoint disturbances; the
objective is the time to reach the user's goal (10 s / 20 s when it never does).

Everything is deterministic given θ (`docs/domains.md` §6): the ``seed`` argument is ignored.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, List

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
    ScenarioResult,
    failed_outcome,
)
from sasgen.domains.occupancy import occupancy_grid
from sasgen.domains.robot.kinematics import DT, Q0, MicoArm

__all__ = [
    "TeleopMethod",
    "TeleopSettings",
    "OCCUPANCY_HI",
    "OCCUPANCY_LO",
    "SOLUTION_LOWER",
    "SOLUTION_UPPER",
    "TeleopDomain",
    "clip_solution",
    "regularization_cost",
]

#: Clip box of θ (`docs/domains.md` §3.1): two goals in region 0, five y-disturbances.
GOAL_X = (0.52, 0.68)
GOAL_Y = (-0.08, 0.18)
DISTURBANCE = (-0.05, 0.05)
SOLUTION_LOWER = np.array([GOAL_X[0], GOAL_Y[0]] * 2 + [DISTURBANCE[0]] * 5)
SOLUTION_UPPER = np.array([GOAL_X[1], GOAL_Y[1]] * 2 + [DISTURBANCE[1]] * 5)
#: Index groups whose violations are summed, then squared (`docs/domains.md` §3.1).
_REG_GROUPS = ((0, 2), (1, 3), (4, 5, 6, 7, 8))

#: Occupancy bounding box of the robot EE (`docs/domains.md` §3.6).
OCCUPANCY_LO = (0.4, -0.1)
OCCUPANCY_HI = (0.7, 0.2)

#: Waypoint-advance threshold on the user command norm (`docs/domains.md` §3.2).
_WAYPOINT_MIN_COMMAND = 0.005


class TeleopMethod(Choice):
    """How the robot assists (``domain.method``)."""

    shared_autonomy = "shared_autonomy"  # hindsight optimisation, `docs/domains.md` §3.3
    blend = "blend"  # policy blending, App. G.1


@dataclasses.dataclass
class TeleopSettings(DomainSettings):
    """Shared control teleoperation settings (`docs/domains.md` §3): the types; the values are
    in ``conf/domain/teleop.yaml`` and ``teleop_blend.yaml`` (each default lives once)."""

    method: TeleopMethod = MISSING
    max_time: float = MISSING  # episode cap (s)
    waypoint_start: List[float] = MISSING  # (x, y, z) of the first user waypoint W_0
    num_waypoints: int = MISSING  # interior (disturbed) waypoints: 5
    user_command: UserCommand = MISSING


#: θ by name (`docs/domains.md` §3.1), with the clip box as the nominal bounds.
THETA = tuple(
    Parameter(name, float(lo), float(hi), "m")
    for name, lo, hi in zip(
        ["G1 (user goal) x", "G1 (user goal) y", "G2 (distractor) x", "G2 (distractor) y"]
        + [f"waypoint {k} y offset" for k in range(1, 6)], SOLUTION_LOWER, SOLUTION_UPPER)
)
MEASURES = (Measure("goal_distance", "m", "goal distance"),
            Measure("variation", "m", "user waypoint disturbance"))
#: The animation's viewing direction onto the side table (``tabletop.animation.Camera`` fields).
VIEW = {"target": (0.52, 0.12, 0.9), "distance": 1.0, "yaw": 125.0, "pitch": -45.0}
#: The replay figures' goal labels: goal 0 is the user's.
GOAL_LABELS = ("G1 (user goal)", "G2 (distractor)")


def clip_solution(solution: np.ndarray) -> np.ndarray:
    """Element-wise clip of θ to the nominal box (``clip_one_ws``, `docs/domains.md` §3.1)."""
    return np.clip(solution, SOLUTION_LOWER, SOLUTION_UPPER)


def regularization_cost(solution: np.ndarray) -> float:
    """Clip cost ``(Σ v(x_i))² + (Σ v(y_i))² + (Σ v(d_k))²`` (`docs/domains.md` §3.1).

    ``v(z) = max(0, lo − z, z − hi)``: violations are summed per group, then squared.
    """
    solution = np.asarray(solution, dtype=np.float64)
    viol = np.maximum(0.0, np.maximum(SOLUTION_LOWER - solution, solution - SOLUTION_UPPER))
    return float(sum(viol[list(g)].sum() ** 2 for g in _REG_GROUPS))



class TeleopDomain(Domain):
    """Shared control teleoperation (`docs/domains.md` §3).

    Solution layout θ = ``[x_0, y_0, x_1, y_1, d_1, …, d_5]``: goal 0 (the user's goal), goal 1
    (the distractor), the y-offsets of the 5 interior waypoints. Measures: goal distance
    ``‖g_0 − g_1‖`` and waypoint variation ``‖d‖₂`` (§3.5). One occupancy channel (robot EE).

    Attributes:
        method: ``shared_autonomy`` (hindsight optimisation) or ``blend`` (App. G.1).
        max_time: Episode cap in seconds (10, or 20 for blending).
        reg_coeff: Weight of the clip cost in the search objective.
        waypoint_start: ``(x, y, z)`` of the first user waypoint.
        user_command: Order of the user command's clip and z drop (:class:`UserCommand`).
        num_waypoints: Interior (disturbed) waypoints.
        arm: The kinematic MICO arm (its PyBullet client is process-local).
    """

    settings_schema = TeleopSettings
    theta = THETA
    measures = MEASURES
    search_measure_names = tuple(m.name for m in MEASURES)
    occupancy_names = ("robot end effector",)

    def __init__(self, *, cfg: Any) -> None:
        """Builds the domain from its typed settings (:class:`TeleopSettings`, §3).

        Raises:
            ConfigError: On a bad setting, naming its key.
        """
        self._init_common(cfg)
        self.method = TeleopMethod(cfg.method)
        self.max_time = float(cfg.max_time)
        require(math.isfinite(self.max_time) and self.max_time > 0, "domain.max_time",
                f"must be > 0, got {cfg.max_time}")
        start = [float(v) for v in cfg.waypoint_start]
        require(len(start) == 3 and all(math.isfinite(v) for v in start),
                "domain.waypoint_start", f"must be finite [x, y, z], got {start}")
        self.waypoint_start = (start[0], start[1], start[2])
        self.user_command = UserCommand(cfg.user_command)
        self.num_waypoints = int(cfg.num_waypoints)
        require(self.num_waypoints == 5, "domain.num_waypoints",
                "teleop scenarios hold exactly 5 waypoint disturbances")
        self.objective = Objective(
            name="time to reach the user's goal", unit="s", range=(0.0, self.max_time),
            max_time=self.max_time,
            label=f"time to reach the goal (s; {self.max_time:g} = never reached)",
            meaning=f"Episode time until the end effector reaches the user's goal; higher is "
                    f"a slower, more challenging scenario, {self.max_time:g} s means the goal "
                    f"was never reached (time-out).")
        self.arm = MicoArm()

    # ------------------------------------------------------------------ scenario

    def waypoints(self, clipped: np.ndarray) -> np.ndarray:
        """User waypoints ``(num_waypoints + 2, 3)`` of a clipped θ (`docs/domains.md` §3.2).

        ``W = linspace(s, G, 7)`` from the start ``s`` (z = 0.795 in the paper's main config)
        to goal 0 ``G = (x_0, y_0, 0.96)``; ``W_k.y += d_k`` for the interior points. The z
        column only matters for ``user_command=clip_3d``, where the vertical offset between the
        end effector and ``W_k`` counts in the command's norm cap.
        """
        sx, sy, sz = self.waypoint_start
        n = self.num_waypoints + 2
        # x and y from one linspace over flat-z end points, z on its own: np.linspace takes a
        # different arithmetic path when any column has zero step, so this keeps the planar
        # waypoints bit-identical to the released order's (flat-z) computation.
        w = np.linspace([sx, sy, A.GOAL_Z], [clipped[0], clipped[1], A.GOAL_Z], n)
        w[:, 2] = np.linspace(sz, A.GOAL_Z, n)
        w[1 : self.num_waypoints + 1, 1] += clipped[4 : 4 + self.num_waypoints]
        return w

    def simulate(self, solution: np.ndarray, *, seed: int, record: bool = False) -> ScenarioResult:
        """Clips θ, runs the episode and reports time, measures and occupancy (§3.1-§3.6).

        Args:
            solution: Raw θ, shape ``(9,)``.
            seed: Ignored (the domain is deterministic).
            record: Also return per-tick trajectories.

        Raises:
            ValueError: On a wrong-shape solution.
        """
        del seed
        theta = np.asarray(solution, dtype=np.float64)
        if theta.shape != (self.solution_dim,):
            raise ValueError(
                f"{self.name}: solution must have shape ({self.solution_dim},), got {theta.shape}"
            )
        clipped = clip_solution(theta)
        reg = regularization_cost(theta)
        goals = (A.make_goal(clipped[0], clipped[1]), A.make_goal(clipped[2], clipped[3]))
        waypoints = self.waypoints(clipped)
        episode = self._run_episode(goals, waypoints, record=record)
        time = episode["time"]
        distance = math.hypot(clipped[0] - clipped[2], clipped[1] - clipped[3])
        variation = float(np.sqrt(np.sum(clipped[4:9] ** 2)))
        measures = np.array([distance, variation])
        occupancy = occupancy_grid(episode["xy"], OCCUPANCY_LO, OCCUPANCY_HI)[None]
        trajectories = None
        if record:
            trajectories = {
                "t": episode["t"],
                "robot_ee": episode["robot_ee"],
                "robot_quat": episode["robot_quat"],
                "robot_q": episode["robot_q"],
                "belief": episode["belief"],
                "goals": np.array([g.position for g in goals]),
                "waypoints": waypoints,
            }
        return ScenarioResult(
            ok=True,
            objective=time,
            search_objective=time - self.reg_coeff * reg,
            measures=measures,
            search_measures=measures.copy(),
            reg_cost=reg,
            occupancy=occupancy,
            scenario=clipped,
            info={
                "ticks": episode["ticks"],
                "reached_goal": episode["reached"],
                "final_waypoint": episode["waypoint"],
                "final_belief_goal0": episode["belief0"],
                "bounded_solves": episode["bounded"],
            },
            trajectories=trajectories,
        )

    def _run_episode(
        self, goals: tuple[A.Goal, A.Goal], waypoints: np.ndarray, *, record: bool
    ) -> dict[str, Any]:
        """The tick loop of `docs/domains.md` §3.4 (``old_execute_policy``).

        Per tick ``itr`` (t = itr·dt): (1) stop at max_time; (2) FK, record the start-of-tick
        EE; (3) user command towards the current waypoint and waypoint advance; (4) belief
        update; (5) assisted / blended twist, executed on the arm; (6) goal check on the
        start-of-tick pose: reaching goal 0 ends the episode.
        """
        arm = self.arm
        arm.set_q(Q0)
        predictor = A.GoalPredictor(n_goals=len(goals))
        blend = self.method is TeleopMethod.blend
        max_time = self.max_time
        quat_thr = A.QUAT_THRESHOLD_TELEOP
        wx = waypoints[:, 0].tolist()
        wy = waypoints[:, 1].tolist()
        wz = waypoints[:, 2].tolist()
        clip_3d = self.user_command is UserCommand.clip_3d
        last = len(wx) - 1
        goal0, goal1 = goals
        evaluate = A.evaluate_goal
        twist_fn = A.blend_twist if blend else A.hindsight_twist
        k = 0
        human_goal_reached = False
        time = max_time
        reached = False
        bounded = 0
        xy: list[tuple[float, float]] = []
        rec: dict[str, list[Any]] = {"t": [], "ee": [], "quat": [], "q": [], "belief": []}
        itr = 0
        while True:
            itr += 1
            # (1) Termination by time: exactly max_time/dt ticks can execute.
            if itr * DT > max_time:
                time = max_time
                itr -= 1
                break
            # (2) Start-of-tick EE pose.
            p, quat = arm.ee_pose()
            xy.append((p[0], p[1]))
            if record:
                rec["t"].append(itr * DT)
                rec["ee"].append(p)
                rec["quat"].append(quat)
                rec["q"].append(arm.q)
            # (3) User command (§3.2). The user's own goal test is the same test on the same
            # pose as step 6, so the episode ends on the tick it succeeds and the "v = 0 after
            # reaching the goal" branch never acts; it is kept for fidelity. The advance test
            # reads the norm of the capped command in its order's space: 3-D for clip_3d,
            # planar for drop_z_first (the released code, kept bit for bit).
            at_user_goal = A.at_goal(p, quat, goal0, quat_thr)
            if human_goal_reached:
                v = (0.0, 0.0, 0.0)
            else:
                if clip_3d:
                    v, v_norm = A.user_command(p, (wx[k], wy[k], wz[k]), clip_3d=True)
                else:
                    v = A.user_bot(p, (wx[k], wy[k]))
                    v_norm = math.hypot(v[0], v[1])
                if k < last and (wx[k] < p[0] or v_norm < _WAYPOINT_MIN_COMMAND):
                    k += 1  # takes effect next tick
                if at_user_goal:
                    human_goal_reached = True
            u = A.user_twist(v)
            # (4) Belief update with robot V / Q (targets chosen at the start-of-tick pose).
            e0 = evaluate(p, quat, u, goal0, act_after_user=True)
            e1 = evaluate(p, quat, u, goal1, act_after_user=True)
            predictor.update((e0.q_value, e1.q_value), (e0.value, e1.value))
            probs = predictor.probs
            if record:
                rec["belief"].append(probs)
            # (5) Assisted twist, executed (no collision / joint-limit handling in teleop).
            xi = twist_fn((e0.action, e1.action), probs, u)
            bounded += arm.execute_twist(xi).bounded
            # (6) Goal check on the start-of-tick pose; first goal in index order. Goal 0 is
            # checked first, so reaching it stops the episode even when goal 1 overlaps.
            if at_user_goal:
                time = min(max(itr * DT, 0.0), max_time)
                reached = True
                break
        out: dict[str, Any] = {
            "time": float(time),
            "ticks": itr,
            "reached": reached,
            "waypoint": k,
            "belief0": predictor.probs[0],
            "bounded": int(bounded),
            "xy": np.array(xy),
        }
        if record:
            out["t"] = np.array(rec["t"])
            out["robot_ee"] = np.array(rec["ee"]).reshape(-1, 3)
            out["robot_quat"] = np.array(rec["quat"]).reshape(-1, 4)
            out["robot_q"] = np.array(rec["q"]).reshape(-1, 6)
            out["belief"] = np.array(rec["belief"]).reshape(-1, len(goals))
        return out

    # ------------------------------------------------------------------ sampling / surrogate

    def sample_uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Uniform samples in the clip box, shape ``(n, 9)`` (`docs/domains.md` §3.1)."""
        return rng.uniform(SOLUTION_LOWER, SOLUTION_UPPER, size=(n, self.solution_dim))

    # ------------------------------------------------------------------ reading results

    def outcome(self, result: ScenarioResult) -> EpisodeOutcome:
        """Reached the user's goal at t, or timed out (`docs/domains.md` §3.4)."""
        cap = self.max_time
        if not result.ok:
            return failed_outcome(result, cap)
        info = dict(result.info or {})
        t = float(result.objective)
        details = ()
        if "final_belief_goal0" in info:
            details = (f"final belief in the user's goal: {float(info['final_belief_goal0']):.3f}",)
        if info.get("reached_goal", t < cap):
            return EpisodeOutcome("reached_goal", t, cap, f"reached the goal at {t:.2f} s",
                                  details)
        return EpisodeOutcome("timed_out", cap, cap,
                              f"timed out at {cap:g} s: the robot never reached the goal", details)

    def draw_topdown(self, trajectories: Mapping[str, np.ndarray], path: Path, *, title: str,
                     outcome: str) -> Path:
        """The side table from above: placement region 0, goals, waypoints and EE path."""
        from sasgen.domains.tabletop.layout import PLACEMENT_REGIONS
        from sasgen.domains.tabletop.topdown import plot_topdown

        return plot_topdown(trajectories, path, regions=PLACEMENT_REGIONS[:1], title=title,
                            goal_labels=_goal_labels(trajectories), outcome=outcome)

    def animate(self, trajectories: Mapping[str, np.ndarray], path: Path, *, frames: int,
                fps: int, width: int, height: int, trail: int,
                title: str) -> tuple[Path, bool | None]:
        """The MICO arm over the side table in PyBullet's TinyRenderer."""
        from sasgen.domains.tabletop.animation import Camera, render_gif

        return render_gif(trajectories, path, view=Camera(**VIEW), frames=frames, fps=fps, width=width,
                          height=height, trail=trail, title=title,
                          goal_labels=_goal_labels(trajectories))

    def surrogate_regularization(self, solutions):
        """The clip cost of :func:`regularization_cost` in torch, ``(B, 9) -> (B,)`` (§5)."""
        import torch

        lower = torch.as_tensor(SOLUTION_LOWER, dtype=solutions.dtype, device=solutions.device)
        upper = torch.as_tensor(SOLUTION_UPPER, dtype=solutions.dtype, device=solutions.device)
        viol = torch.clamp(lower - solutions, min=0.0) + torch.clamp(solutions - upper, min=0.0)
        cost = torch.zeros(solutions.shape[0], dtype=solutions.dtype, device=solutions.device)
        for group in _REG_GROUPS:
            cost = cost + viol[:, list(group)].sum(dim=1) ** 2
        return cost


def _goal_labels(trajectories: Mapping[str, np.ndarray]) -> list[str]:
    n = len(np.asarray(trajectories["goals"]).reshape(-1, 3))
    return list(GOAL_LABELS) if n == 2 else [f"G{i + 1}" for i in range(n)]
