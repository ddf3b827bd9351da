"""Corridor: a mobile robot drives down a corridor while a human walks in it (docs/extending.md).

The robot (a disc) starts at one end and drives to the other with a reactive planner: full speed
along the corridor, a sidestep to pass the human with a lateral margin, slowing down (and
stopping) when the human is close ahead on its line. The human walks a straight line from a start
to a goal at a constant speed and pauses once on the way; it ignores the robot. θ (7-D) sets the
human's start, goal, speed and hesitation; the objective is the robot's time to the end of the
corridor (``max_time`` when it never gets there). Deterministic given θ: ``seed`` is unused.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, List

import numpy as np

from sasgen.domains import (
    MISSING,
    Domain,
    DomainSettings,
    EpisodeOutcome,
    Measure,
    Objective,
    Parameter,
    ScenarioError,
    ScenarioResult,
    require,
)
from sasgen.domains.occupancy import occupancy_grid


@dataclasses.dataclass
class CorridorSettings(DomainSettings):
    """The corridor's own settings (types only; the values are in ``corridor.yaml``)."""

    length: float = MISSING  # corridor length along x (m)
    width: float = MISSING  # corridor width along y (m)
    robot_radius: float = MISSING  # m
    human_radius: float = MISSING  # m
    robot_start: List[float] = MISSING  # (x, y) of the robot's start (m)
    robot_goal: List[float] = MISSING  # (x, y) of the end of its drive (m)
    robot_speed: float = MISSING  # speed limit (m/s)
    sense_distance: float = MISSING  # the robot reacts to a human within this clearance (m)
    slow_distance: float = MISSING  # clearance ahead below which it slows down (m)
    stop_distance: float = MISSING  # clearance ahead at which it stops (m)
    margin: float = MISSING  # lateral clearance it keeps when passing (m)
    steer_time: float = MISSING  # time constant of its sidestep (s)
    human_x: List[float] = MISSING  # nominal range of the human's start and goal x (m)
    human_speed: List[float] = MISSING  # nominal range of the walking speed (m/s)
    pause: List[float] = MISSING  # nominal range of the pause duration (s)
    max_time: float = MISSING  # episode cap (s)
    dt: float = MISSING  # tick (s)


class CorridorDomain(Domain):
    """θ = [start x, start y, goal x, goal y, speed, pause point, pause duration] of the human.

    Measures: the angle between the human's heading and the robot's (0° = same way, 180° = head
    on; a standing human counts as 0°) and the closest clearance between the two discs (0 =
    contact). One occupancy grid: the robot's path over the corridor.
    """

    settings_schema = CorridorSettings
    measures = (Measure("crossing_angle", "deg", "human heading vs. robot's"),
                Measure("closest_approach", "m", "closest robot-human clearance"))
    search_measure_names = ("crossing_angle", "closest_approach")
    occupancy_names = ("robot",)

    def __init__(self, *, cfg: Any) -> None:
        self._init_common(cfg)
        for key in ("length", "width", "robot_radius", "human_radius", "robot_speed",
                    "sense_distance", "slow_distance", "steer_time", "max_time", "dt"):
            value = float(cfg[key])
            require(math.isfinite(value) and value > 0, f"domain.{key}", f"must be > 0, got {value}")
            setattr(self, key, value)
        self.stop_distance, self.margin = float(cfg.stop_distance), float(cfg.margin)
        require(0 <= self.stop_distance < self.slow_distance, "domain.stop_distance",
                f"must be in [0, slow_distance), got {self.stop_distance}")
        require(self.margin >= 0, "domain.margin", f"must be >= 0, got {self.margin}")
        require(self.width > 2 * max(self.robot_radius, self.human_radius), "domain.width",
                "must leave room for the robot and the human")
        require(self.max_time / self.dt <= 10_000, "domain.dt", "max_time / dt must be <= 10000")
        for key in ("robot_start", "robot_goal"):
            x, y = (float(v) for v in cfg[key])
            inside = 0 <= x <= self.length and self.robot_radius <= y <= self.width - self.robot_radius
            require(inside, f"domain.{key}", f"must lie in the corridor, got {[x, y]}")
        self.start, self.goal = tuple(cfg.robot_start), tuple(cfg.robot_goal)
        require(self.start[0] < self.goal[0], "domain.robot_goal", "must lie ahead (+x) of the start")
        for key in ("human_x", "human_speed", "pause"):
            lo, hi = (float(v) for v in cfg[key])
            require(0 <= lo < hi, f"domain.{key}", f"must be [low, high] with 0 <= low < high, "
                    f"got {[lo, hi]}")
        require(cfg.human_speed[0] > 0, "domain.human_speed", "the low end must be > 0")
        y_lo, y_hi = self.human_radius, self.width - self.human_radius
        bounds = [("human start x", *cfg.human_x, "m"), ("human start y", y_lo, y_hi, "m"),
                  ("human goal x", *cfg.human_x, "m"), ("human goal y", y_lo, y_hi, "m"),
                  ("human speed", *cfg.human_speed, "m/s"), ("pause point", 0.0, 1.0, ""),
                  ("pause duration", *cfg.pause, "s")]
        self.theta = tuple(Parameter(n, float(lo), float(hi), u) for n, lo, hi, u in bounds)
        self.lower, self.upper = self.theta_lower, self.theta_upper
        self.objective = Objective(
            name="robot's time to the end", unit="s", range=(0.0, self.max_time),
            max_time=self.max_time, label=f"time to the end (s; {self.max_time:g} = never)",
            meaning="Time the robot needs to reach the end of the corridor; higher is a more "
                    f"obstructive human, {self.max_time:g} s means the robot never got there.")

    def clip_cost(self, solution: np.ndarray) -> float:
        """Squared distance of a raw θ from the nominal box (the clip's regularization cost)."""
        viol = np.maximum(0.0, np.maximum(self.lower - solution, solution - self.upper))
        return float(np.sum(viol**2))

    def simulate(self, solution: np.ndarray, *, seed: int, record: bool = False) -> ScenarioResult:
        del seed  # deterministic
        theta = np.asarray(solution, dtype=np.float64)
        clipped = np.clip(theta, self.lower, self.upper)
        if math.dist(clipped[:2], self.start) < self.robot_radius + self.human_radius:
            raise ScenarioError("the human starts on the robot")  # docs/extending.md §4.5
        reg = self.clip_cost(theta)
        ep = self._episode(*clipped.tolist())
        sx, sy, gx, gy = clipped[:4]
        angle = math.degrees(math.atan2(abs(gy - sy), gx - sx))
        measures = np.array([angle, max(ep["min_clearance"], 0.0)])
        robot = np.array(ep["robot"])
        occupancy = occupancy_grid(robot, (0.0, 0.0), (self.length, self.width))[None]
        trajectories = None
        if record:
            trajectories = {"t": self.dt * np.arange(len(robot)), "robot": robot,
                            "human": np.array(ep["human"]), "human_goal": clipped[2:4].copy(),
                            "robot_goal": np.array(self.goal, dtype=np.float64)}
        info = {k: ep[k] for k in ("reached", "blocked", "min_clearance", "held_s", "ticks")}
        info["contact"] = ep["min_clearance"] <= 0.0
        return ScenarioResult(ok=True, objective=ep["time"],
                              search_objective=ep["time"] - self.reg_coeff * reg,
                              measures=measures, search_measures=measures.copy(), reg_cost=reg,
                              occupancy=occupancy, scenario=clipped, info=info,
                              trajectories=trajectories)

    def _episode(self, sx, sy, gx, gy, speed, point, pause) -> dict[str, Any]:
        """The tick loop, in plain floats (a few microseconds per tick)."""
        dt, v_max, rr, rh = self.dt, self.robot_speed, self.robot_radius, self.human_radius
        slow, stop, sense = self.slow_distance, self.stop_distance, self.sense_distance
        sep, on_line = rr + rh + self.margin, rr + rh + 0.5 * self.margin
        y_lo, y_hi = rr, self.width - rr
        x, y = float(self.start[0]), float(self.start[1])
        end_x, lane_y = float(self.goal[0]), float(self.goal[1])
        path = math.hypot(gx - sx, gy - sy)
        ux, uy = ((gx - sx) / path, (gy - sy) / path) if path > 1e-9 else (0.0, 0.0)
        halt = point * path  # where the human pauses, and from when to when
        t_halt, t_go = halt / speed, halt / speed + pause

        def human_at(t: float) -> tuple[float, float]:
            walked = speed * t if t < t_halt else (halt if t < t_go else speed * (t - pause))
            walked = min(walked, path)
            return sx + ux * walked, sy + uy * walked

        robot, human = [(x, y)], []
        min_c, held, reached, blocked = math.inf, 0, False, False
        ticks = int(round(self.max_time / dt))
        tick = 0
        while tick < ticks:
            hx, hy = human_at(tick * dt)
            human.append((hx, hy))
            dx, dy = hx - x, hy - y
            c = math.hypot(dx, dy) - rr - rh
            min_c = min(min_c, c)
            vx, target = v_max, lane_y
            blocked = False
            if c < sense and dx > -(rr + rh):  # the human is near and not behind: pass it
                side = 1.0 if dy < 0 or (dy == 0 and hy <= 0.5 * self.width) else -1.0
                target = hy + side * sep
                if not y_lo <= target <= y_hi and y_lo <= hy - side * sep <= y_hi:
                    target = hy - side * sep  # no room on that side: take the other one
                target = min(max(target, y_lo), y_hi)
                if dx > 0 and abs(dy) < on_line:  # no room to pass it: slow down, stop
                    vx = v_max * min(max((c - stop) / (slow - stop), 0.0), 1.0)
                    blocked = vx < 0.05 * v_max
            vy = max(-v_max, min(v_max, (target - y) / self.steer_time))
            norm = math.hypot(vx, vy)
            if norm > v_max:
                vx, vy = vx * v_max / norm, vy * v_max / norm
            held += vx < 0.05 * v_max
            x, y = min(x + vx * dt, end_x), min(max(y + vy * dt, y_lo), y_hi)
            robot.append((x, y))
            tick += 1
            if x >= end_x - 1e-9:
                reached = True
                break
        t = tick * dt
        human.append(human_at(t))  # where both are at the end
        min_c = min(min_c, math.hypot(human[-1][0] - x, human[-1][1] - y) - rr - rh)
        return {"time": min(t, self.max_time) if reached else self.max_time, "reached": reached,
                "blocked": blocked, "min_clearance": min_c, "held_s": held * dt, "ticks": tick,
                "robot": robot, "human": human}

    def surrogate_regularization(self, solutions):
        """:meth:`clip_cost` in torch, ``(B, 7) -> (B,)``."""
        import torch

        lower = torch.as_tensor(self.lower, dtype=solutions.dtype, device=solutions.device)
        upper = torch.as_tensor(self.upper, dtype=solutions.dtype, device=solutions.device)
        viol = torch.clamp(lower - solutions, min=0.0) + torch.clamp(solutions - upper, min=0.0)
        return (viol**2).sum(dim=1)

    def outcome(self, result: ScenarioResult) -> EpisodeOutcome:
        if not result.ok:
            return super().outcome(result)
        info, cap = result.info, self.max_time
        details = (f"closest clearance {info['min_clearance']:.2f} m"
                   + (" (contact)" if info["contact"] else ""),
                   f"held back (under 5% speed) for {info['held_s']:.1f} s")
        if info["reached"]:
            t = float(result.objective)
            return EpisodeOutcome("reached_goal", t, cap, f"robot reached the end at {t:.2f} s",
                                  details)
        why = "blocked by the human" if info["blocked"] else "still working around the human"
        return EpisodeOutcome("timed_out", cap, cap, f"timed out at {cap:g} s: {why}", details)

    def draw_topdown(self, trajectories: Mapping[str, np.ndarray], path: Path, *, title: str,
                     outcome: str) -> Path:
        """The corridor from above: both paths, starts (o), goals (x), closest approach."""
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle, Rectangle

        robot, human = np.asarray(trajectories["robot"]), np.asarray(trajectories["human"])
        fig = Figure(figsize=(8.0, 3.0), layout="constrained")
        ax = fig.add_subplot()
        ax.add_patch(Rectangle((0, 0), self.length, self.width, fill=False, lw=2, color="0.3"))
        for xy, goal, color, r, name in ((robot, trajectories["robot_goal"], "tab:blue",
                                          self.robot_radius, "robot"),
                                         (human, trajectories["human_goal"], "tab:orange",
                                          self.human_radius, "human")):
            ax.plot(xy[:, 0], xy[:, 1], "-", color=color, lw=1.5, label=f"{name} (o start, x goal)")
            ax.plot(*xy[0], "o", color=color, ms=6)
            ax.plot(*np.asarray(goal), "x", color=color, ms=8, mew=2)
            ax.add_patch(Circle(tuple(xy[-1]), r, color=color, alpha=0.35))
        k = int(np.argmin(np.hypot(*(robot - human).T)))
        ax.plot(*np.stack([robot[k], human[k]]).T, ":", color="k", lw=1, label="closest approach")
        ax.set(xlim=(-0.2, self.length + 0.2), ylim=(-0.2, self.width + 0.2), aspect="equal",
               xlabel="x (m)", ylabel="y (m)")
        ax.set_title(f"{title}\n{outcome}", fontsize=7)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=3, fontsize=7)
        fig.savefig(path, dpi=150)
        return Path(path)
