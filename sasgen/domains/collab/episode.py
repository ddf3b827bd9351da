"""The collaboration arbiter loop (AH ``execute_policy``; `docs/domains.md` §4.8) in its exact order.

Per tick ``itr = 1, 2, …`` (dt = 0.025 s):

1. ``itr·dt > max_time`` → time = max_time, stop (≤ 4000 ticks).
2. Robot EE pose ``T_ee`` (FK) and human pose ``T_h`` at the start of the tick.
3. Human state machine → ``(v, status)``: "waiting" → permit if the goal is free (block it, store
   the pose, ``robot_inference_on = False``) else human wait += dt; "done" / "resetting" →
   unblock, teleport the human to its start ("done" also sets human_done); "moving to goal" →
   ``robot_inference_on = True``.
4. ``u = 0.2·v``.
5. Belief update with ``(T_h, u)`` if ``robot_inference_on`` else with the stored pose at the
   permit and ``u``; the robot pose (and so F) is always refreshed.
6. Robot state machine → ``(ξ, status)``: "waiting" → permit if free else robot wait += dt;
   "done" / "resetting" → unblock, teleport the arm to its (current) init configuration.
7. If the robot cannot move → ``human.stop_reset()``.
8. Execute ξ (§2.3); if the joint-limit flag fires or the arm self-collides → flip the init
   (``q_init[0] −= π`` if ``> −π`` else ``+= π``), teleport there, replan.
9. Move the human by v from ``T_h``.
10. Record the start-of-tick positions (on a "resetting"/"done" tick the goal position).
11. ``max_wrong_goal_prob`` with the belief after step 6.
12. Both done → time = itr·dt, stop.

Documented reference behaviours reproduced here (`docs/domains.md` §4.8, §6):

* DEADLOCK → 100 s: ``robot_inference_on`` only becomes True on the human's "moving to goal"
  tick. If the robot finishes a non-final goal after the human was permitted on its last goal,
  the robot idles with ``can_move = False`` forever and the episode times out (rare).
* STALE-BELIEF SPIKE: when the human leaves its reset while the robot is still moving (sticky
  reset flag), the belief still puts ≈0.99 on the goal just finished, now "wrong" → the
  wrong-goal measure records ≈0.99.
* TELEPORT PATH LENGTH: the robot path length sums consecutive recorded EE positions, including
  the jumps of resets and replanning flips.
* HUMAN PRIORITY: the human is processed first, so it wins a free goal both reach in one tick.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from sasgen.domains import assistance as A
from sasgen.domains.collab.collision import SelfCollisionMonitor
from sasgen.domains.collab.human import CollabHuman, Status
from sasgen.domains.collab.robot import CollabPolicy, CollabRobot
from sasgen.domains.robot.kinematics import DT, Q0, MicoArm

__all__ = ["EpisodeResult", "run_episode", "flip_init"]


def flip_init(q0: float) -> float:
    """Replanning flip of joint 1 of the init configuration (§4.7): −2.38 ↔ −5.52."""
    return q0 - (math.pi if q0 > -math.pi else -math.pi)


@dataclasses.dataclass
class EpisodeResult:
    """Raw outcome of one collaboration episode.

    Attributes:
        time: Completion time (s), or ``max_time`` on timeout.
        ticks: Executed ticks (= recorded samples).
        timed_out: Whether the episode hit ``max_time``.
        human_wait: Seconds the human waited for a blocked goal.
        robot_wait: Seconds the robot waited for a blocked goal.
        max_wrong_goal_prob: Measure m2 of Collaboration I (§4.9).
        robot_path_length: Measure m1 of Collaboration II (incl. teleports).
        human_path_length: Same for the hand (unused measure).
        replans_joint_limit: Replans triggered by the joint-limit flag.
        replans_self_collision: Replans triggered by self collision.
        robot_goal_order: Goals in the order the robot stopped at them.
        human_xy: Start-of-tick hand positions (ticks, 2).
        robot_xy: Start-of-tick EE positions (ticks, 2).
        stats: Counters (bounded solves, collision queries, ...).
        trajectories: Per-tick records when ``record=True``.
    """

    time: float
    ticks: int
    timed_out: bool
    human_wait: float
    robot_wait: float
    max_wrong_goal_prob: float
    robot_path_length: float
    human_path_length: float
    replans_joint_limit: int
    replans_self_collision: int
    robot_goal_order: list[int]
    human_xy: np.ndarray
    robot_xy: np.ndarray
    stats: dict[str, Any]
    trajectories: dict[str, np.ndarray] | None = None


@dataclasses.dataclass
class _Arbiter:
    """The arbiter's bookkeeping over one episode (what the steps of a tick share)."""

    init_q: list[float]
    block: list[bool]
    inference_on: bool = True
    human_done: bool = False
    robot_done: bool = False
    human_wait: float = 0.0
    robot_wait: float = 0.0
    goal_human_pose: tuple[float, float, float] | None = None
    max_wrong: float = 0.0
    replans_jl: int = 0
    replans_sc: int = 0
    bounded: int = 0
    path_r: float = 0.0
    path_h: float = 0.0
    pose: Any = None  # start-of-tick EE pose; None after the arm moved or teleported
    prev_ee: tuple[float, ...] | None = None
    prev_h: tuple[float, ...] | None = None
    human_xy: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    robot_xy: list[tuple[float, float]] = dataclasses.field(default_factory=list)


def _human_step(st: _Arbiter, human: CollabHuman, p_h: tuple[float, float, float]) -> Any:
    """Step 3: the human's state machine and the goal arbitration; returns its velocity v."""
    v, hs = human.tick()
    g = human.cur_goal
    if hs is Status.WAITING:
        if not st.block[g]:
            st.block[g] = True
            human.permit()
            st.goal_human_pose = p_h
            st.inference_on = False
        else:
            st.human_wait += DT
    elif hs is Status.DONE:
        st.human_done = True
        st.block[g] = False
        human.teleport_to_start()
    elif hs is Status.RESETTING:
        st.block[g] = False
        human.teleport_to_start()
    elif hs is Status.MOVING:
        # The only place inference is switched back on: after the human's last permit it
        # stays off, which is the reference's DEADLOCK → 100 s (module docstring).
        st.inference_on = True
    return v


def _robot_step(st: _Arbiter, *, arm: MicoArm, human: CollabHuman, robot: CollabRobot, v: Any,
                p_h: tuple[float, float, float], pose: Any) -> Any:
    """Steps 4-7: belief update, the robot's state machine and arbitration; returns ξ or None."""
    policy = robot.policy
    u = A.user_twist(v)
    policy.update_belief(p_h if st.inference_on else st.goal_human_pose, u)
    policy.set_robot_pose(*pose)
    xi, rs, j = robot.tick(st.inference_on)
    if rs is Status.WAITING:
        if not st.block[j]:
            st.block[j] = True
            robot.permit()
        else:
            st.robot_wait += DT
    elif rs is Status.DONE:
        st.robot_done = True
        st.block[j] = False
        arm.teleport(st.init_q)
        st.pose = None
    elif rs is Status.RESETTING:
        st.block[j] = False
        arm.teleport(st.init_q)
        st.pose = None
    # 7. Synchrony hack: the human's reset ends only after the robot could not move.
    if not robot.can_move:
        human.stop_reset()
    return xi


def _execute(st: _Arbiter, *, arm: MicoArm, robot: CollabRobot,
             monitor: SelfCollisionMonitor | None, xi: Any) -> None:
    """Step 8: executes the twist; on the joint-limit flag or a self collision, replans."""
    solution = arm.execute_twist(xi)
    st.bounded += solution.bounded
    st.pose = None
    flag = solution.joint_limit_reached
    collided = False
    if not flag and monitor is not None:
        collided = monitor.check()
    if flag or collided:
        st.replans_jl += flag
        st.replans_sc += collided
        st.init_q[0] = flip_init(st.init_q[0])
        arm.teleport(st.init_q)
        robot.replan()


def _end_of_tick(st: _Arbiter, *, human: CollabHuman, predictor: Any, n_goals: int, v: Any,
                 p_h: tuple[float, float, float], p_ee: tuple[float, float, float]) -> Any:
    """Steps 9-11: human motion, the start-of-tick records and the wrong-goal measure; returns
    the belief."""
    if v[0] != 0.0 or v[1] != 0.0 or v[2] != 0.0:
        human.move(v)
    st.human_xy.append((p_h[0], p_h[1]))
    st.robot_xy.append((p_ee[0], p_ee[1]))
    if st.prev_ee is not None:
        st.path_r += math.dist(st.prev_ee, p_ee)  # includes teleport jumps (reference)
        st.path_h += math.dist(st.prev_h, p_h)
    st.prev_ee, st.prev_h = p_ee, p_h
    # 11. Wrong-goal probability with the belief after step 6 (a belief still on the goal the
    # human just left gives the reference's STALE-BELIEF SPIKE ≈ 0.99).
    probs = predictor.probs
    cur = human.cur_goal
    for k in range(n_goals):
        if k != cur and probs[k] > st.max_wrong:
            st.max_wrong = probs[k]
    return probs


_RECORDED = ("t", "robot_ee", "human", "robot_state", "human_state", "belief", "human_goal",
             "robot_goal", "robot_q")


def _trajectories(rec: dict[str, list[Any]], n_goals: int) -> dict[str, np.ndarray]:
    return {
        "t": np.asarray(rec["t"], dtype=np.float64),
        "robot_ee": np.asarray(rec["robot_ee"], dtype=np.float64).reshape(-1, 3),
        "human": np.asarray(rec["human"], dtype=np.float64).reshape(-1, 3),
        "robot_state": np.asarray(rec["robot_state"], dtype=np.int8),
        "human_state": np.asarray(rec["human_state"], dtype=np.int8),
        "belief": np.asarray(rec["belief"], dtype=np.float64).reshape(-1, n_goals),
        "human_goal": np.asarray(rec["human_goal"], dtype=np.int8),
        "robot_goal": np.asarray(rec["robot_goal"], dtype=np.int8),
        "robot_q": np.asarray(rec["robot_q"], dtype=np.float64).reshape(-1, 6),
    }


def run_episode(
    *,
    arm: MicoArm,
    human: CollabHuman,
    robot: CollabRobot,
    monitor: SelfCollisionMonitor | None,
    max_time: float = 100.0,
    q_init: tuple[float, ...] = Q0,
    record: bool = False,
) -> EpisodeResult:
    """Runs the arbiter loop of `docs/domains.md` §4.8 until both agents are done or time is up.

    The steps of a tick are the module's helpers (``_human_step``, ``_robot_step``,
    ``_execute``, ``_end_of_tick``), looked up at call time, so a profiler can wrap them from
    outside (``benchmarks/collab_throughput.py``).

    Args:
        arm: The arm (reset to ``q_init`` here).
        human: Fresh human state machine.
        robot: Fresh robot state machine (its policy holds the belief).
        monitor: Self-collision monitor; None disables the self-collision trigger.
        max_time: Episode cap (100 s).
        q_init: Initial (and reset) configuration; joint 1 flips on replanning.
        record: Also return per-tick trajectories and state codes.
    """
    policy: CollabPolicy = robot.policy
    predictor = policy.predictor
    n_goals = policy.n_goals
    st = _Arbiter(init_q=list(q_init), block=[False] * n_goals)
    arm.set_q(st.init_q)
    if monitor is not None:
        monitor.reset()
        calls0, queries0 = monitor.calls, monitor.queries
    rec: dict[str, list[Any]] = {k: [] for k in _RECORDED}
    timed_out = False
    itr = 0
    while True:
        itr += 1
        # 1. Time limit.
        if itr * DT > max_time:
            itr -= 1
            elapsed = max_time
            timed_out = True
            break
        # 2. Start-of-tick poses (FK only when the arm moved or teleported).
        if st.pose is None:
            st.pose = arm.ee_pose()
        pose = st.pose
        p_ee = pose[0]
        p_h = (human.position[0], human.position[1], human.position[2])
        if record:
            rec["robot_q"].append(arm.q)
        v = _human_step(st, human, p_h)
        xi = _robot_step(st, arm=arm, human=human, robot=robot, v=v, p_h=p_h, pose=pose)
        if xi is not None:
            _execute(st, arm=arm, robot=robot, monitor=monitor, xi=xi)
        probs = _end_of_tick(st, human=human, predictor=predictor, n_goals=n_goals, v=v, p_h=p_h,
                             p_ee=p_ee)
        if record:
            rec["t"].append(itr * DT)
            rec["robot_ee"].append(p_ee)
            rec["human"].append(p_h)
            rec["robot_state"].append(int(robot.state))
            rec["human_state"].append(int(human.state))
            rec["belief"].append(probs)
            rec["human_goal"].append(human.cur_goal)
            rec["robot_goal"].append(-1 if robot.goal is None else robot.goal)
        # 12. Both done.
        if st.human_done and st.robot_done:
            elapsed = itr * DT
            break

    stats: dict[str, Any] = {"bounded_solves": int(st.bounded)}
    if monitor is not None:
        stats["collision_checks"] = monitor.calls - calls0
        stats["collision_pair_queries"] = monitor.queries - queries0
    return EpisodeResult(
        time=float(elapsed),
        ticks=itr,
        timed_out=timed_out,
        human_wait=st.human_wait,
        robot_wait=st.robot_wait,
        max_wrong_goal_prob=float(st.max_wrong),
        robot_path_length=st.path_r,
        human_path_length=st.path_h,
        replans_joint_limit=st.replans_jl,
        replans_self_collision=st.replans_sc,
        robot_goal_order=list(policy.visited),
        human_xy=np.asarray(st.human_xy, dtype=np.float64).reshape(-1, 2),
        robot_xy=np.asarray(st.robot_xy, dtype=np.float64).reshape(-1, 2),
        stats=stats,
        trajectories=_trajectories(rec, n_goals) if record else None,
    )
