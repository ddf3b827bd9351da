"""Cheaper, exact self-collision schedule for the collaboration robot (`docs/domains.md` §4.7, §7).

The replanning trigger checks robot self collision after every executed twist. A full check is
one ``getClosestPoints`` per link pair of :data:`~sasgen.domains.robot.SELF_COLLISION_PAIRS`
(the expensive PyBullet call). This module skips pairs that provably cannot be in contact:

* When a pair is queried, PyBullet also reports its distance ``d`` (queries use a 10 cm
  horizon; no point within it means ``d ≥ 10 cm``).
* Between queries, the pair's separation can shrink by at most the relative displacement of the
  two links. With link A fixed, a rotation ``Δq_J`` of a joint J on the kinematic path between A
  and B moves every point x of B by at most ``|Δq_J|·‖x − o_J‖`` (arc ≥ chord), and
  ``‖x − o_J‖ ≤ ρ_J`` = (sum of the joint-origin offsets along the tree path from J's frame to
  B's frame) + (radius of B's collision geometry about its frame). These bounds come from the
  URDF. Summed over ticks and joints, ``Σ |Δq_J|·ρ_J`` bounds how much ``d`` can have shrunk.
* A pair is queried again only once that bound reaches ``d − 1 mm``.

The schedule therefore reports a collision on exactly the ticks on which checking every pair
every tick would (the bound is conservative; the decision itself is made by the same
``getClosestPoints(distance=0)`` query :meth:`MicoArm.self_collision` uses whenever a pair comes
within 5 mm). ``tests/domains/test_collab_collision.py`` compares both on random joint walks.
Fingers never move (they are not commanded, §2.2), so they are rigid with the hand.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Sequence

import numpy as np

from sasgen.domains.robot import SELF_COLLISION_PAIRS, MicoArm
from sasgen.domains.robot.kinematics import ARM_JOINT_NAMES
from sasgen.quiet import import_pybullet

pybullet = import_pybullet()

__all__ = ["SelfCollisionMonitor", "motion_bounds"]

#: Distance horizon of the queries (m): pairs farther apart report this distance.
HORIZON = 0.3
#: Pairs closer than this are decided with MicoArm's exact ``distance=0`` query.
EXACT_BELOW = 0.005
#: Safety margin on the motion bound (m).
MARGIN = 0.001


def _shape_radius(geom: ET.Element) -> float:
    """Radius of a URDF collision primitive about its own origin."""
    child = next(iter(geom))
    if child.tag == "cylinder":
        r, length = float(child.get("radius")), float(child.get("length"))
        return math.hypot(r, length / 2)
    if child.tag == "capsule":
        return float(child.get("length")) / 2 + float(child.get("radius"))
    if child.tag == "sphere":
        return float(child.get("radius"))
    if child.tag == "box":
        size = [float(v) for v in child.get("size").split()]
        return 0.5 * math.sqrt(sum(s * s for s in size))
    raise ValueError(f"unsupported collision geometry {child.tag!r} (meshes need a radius)")


def motion_bounds(urdf: str, pairs: Sequence[tuple[str, str]]) -> np.ndarray:
    """``ρ`` of every (pair, arm joint): bound on ``‖x − o_J‖`` for x on the pair's links.

    Args:
        urdf: URDF path.
        pairs: Link-name pairs.

    Returns:
        ``(len(pairs), 6)``; 0 for joints not on the path between the two links.
    """
    root = ET.parse(urdf).getroot()
    parent_joint: dict[str, tuple[str, str, float]] = {}  # child -> (joint, parent, ‖origin‖)
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        xyz = [
            float(v)
            for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()
        ]
        parent_joint[joint.find("child").get("link")] = (
            joint.get("name"),
            joint.find("parent").get("link"),
            math.sqrt(sum(v * v for v in xyz)),
        )
    radius: dict[str, float] = {}
    for link in root.findall("link"):
        r = 0.0
        for col in link.findall("collision"):
            origin = col.find("origin")
            xyz = [
                float(v)
                for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()
            ]
            r = max(r, math.sqrt(sum(v * v for v in xyz)) + _shape_radius(col.find("geometry")))
        radius[link.get("name")] = r

    def chain(link: str) -> list[str]:  # link, parent, ..., root
        out = [link]
        while out[-1] in parent_joint:
            out.append(parent_joint[out[-1]][1])
        return out

    def tree_distance(a: str, b: str) -> float:
        ca, cb = chain(a), chain(b)
        lca = next(x for x in ca if x in cb)
        up = sum(parent_joint[x][2] for x in ca[: ca.index(lca)])
        down = sum(parent_joint[x][2] for x in cb[: cb.index(lca)])
        return up + down

    rho = np.zeros((len(pairs), len(ARM_JOINT_NAMES)))
    for p, (a, b) in enumerate(pairs):
        ca, cb = chain(a), chain(b)
        lca = next(x for x in ca if x in cb)
        on_path = ca[: ca.index(lca)] + cb[: cb.index(lca)]  # links whose parent joint moves
        for link in on_path:
            name = parent_joint[link][0]
            if name not in ARM_JOINT_NAMES:
                continue  # fixed joints and the (never commanded) finger joints
            j = ARM_JOINT_NAMES.index(name)
            # Seen from link a, a rotation of J moves link b about J's axis; J's frame is its
            # child link's frame, so ‖x − o_J‖ ≤ tree distance to b's frame + b's radius.
            rho[p, j] = tree_distance(link, b) + radius[b]
    return rho


class SelfCollisionMonitor:
    """Self-collision test of a :class:`MicoArm` with the conservative skip schedule above.

    Args:
        arm: The arm (its pair list :data:`SELF_COLLISION_PAIRS` and URDF are used).
        every_tick: Disable the schedule (query every pair on every call, like
            :meth:`MicoArm.self_collision`).

    Attributes:
        queries: Number of pair queries made so far (statistics).
        calls: Number of :meth:`check` calls.
    """

    def __init__(self, *, arm: MicoArm, every_tick: bool = False) -> None:
        self.arm = arm
        self.every_tick = every_tick
        self.pair_names = tuple(SELF_COLLISION_PAIRS)
        self.rho = motion_bounds(arm.urdf, self.pair_names)
        self.queries = 0
        self.calls = 0
        self._links: list[tuple[int, int]] | None = None
        self.reset()

    def reset(self) -> None:
        """Forgets all distances (the next call queries every pair)."""
        n = len(self.pair_names)
        self._dist = np.zeros(n)
        self._moved = np.full(n, np.inf)
        self._q_last: list[float] | None = None
        # Lazy accumulation: joint motion since the last per-pair update and its bound with the
        # largest ρ of every joint (≥ every pair's own bound), against the smallest slack.
        self._acc = [0.0] * len(ARM_JOINT_NAMES)
        self._bound = 0.0
        self._slack = -np.inf
        self._rho_max = self.rho.max(axis=0).tolist()

    def check(self) -> bool:
        """Whether the arm is in self collision at its current configuration."""
        self.calls += 1
        arm = self.arm
        if self.every_tick:
            self.queries += len(self.pair_names)
            return arm.self_collision()
        q = arm.q_list  # the arm's list, replaced (never changed in place) when it moves
        last = self._q_last
        if last is not None:
            acc = self._acc
            inc = 0.0
            for j, (qj, lj, rj) in enumerate(zip(q, last, self._rho_max)):
                dq = abs(qj - lj)
                acc[j] += dq
                inc += dq * rj
            self._bound += inc
        self._q_last = q
        if self._bound < self._slack:
            return False  # no pair can have closed its gap
        # Per-pair update (about every other call). The array methods rather than the np.min /
        # np.flatnonzero functions: the same reductions without their dispatch layers.
        moved = self._moved
        moved += self.rho @ np.asarray(self._acc)
        self._acc = [0.0] * len(q)
        self._bound = 0.0
        due = (moved >= self._dist - MARGIN).nonzero()[0]
        collided = self._query(due) if len(due) else False
        self._slack = float((self._dist - moved).min()) - MARGIN
        return collided

    def _query(self, due: np.ndarray) -> bool:
        arm = self.arm
        arm.sync()  # PyBullet's joint state := arm.q
        if self._links is None:
            self._links = [(arm.link_index[a], arm.link_index[b]) for a, b in self.pair_names]
        body, cid = arm.body, arm.client._client
        collided = False
        for p in due.tolist():
            link_a, link_b = self._links[p]
            self.queries += 1
            points = pybullet.getClosestPoints(
                body, body, HORIZON, link_a, link_b, physicsClientId=cid
            )
            d = min((pt[8] for pt in points), default=HORIZON)
            if d < EXACT_BELOW and pybullet.getClosestPoints(
                body, body, 0.0, link_a, link_b, physicsClientId=cid
            ):
                collided = True
                self._dist[p] = 0.0
                self._moved[p] = np.inf  # re-check on the next call
                continue
            self._dist[p] = max(d, 0.0)
            self._moved[p] = 0.0
        return collided
