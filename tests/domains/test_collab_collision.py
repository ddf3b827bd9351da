"""The bounded self-collision schedule equals checking every pair on every call (collision.py)."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from sasgen.domains.collab.collision import SelfCollisionMonitor, motion_bounds
from sasgen.domains.robot import SELF_COLLISION_PAIRS, MicoArm

LOWER = np.array([-np.pi, -3.84, -4.10, -np.pi, -np.pi, -np.pi])
UPPER = np.array([np.pi, 0.70, 0.95, np.pi, np.pi, np.pi])


@pytest.fixture(scope="module")
def arm() -> MicoArm:
    return MicoArm()


def test_motion_bounds_shape_and_structure(arm: MicoArm) -> None:
    rho = motion_bounds(arm.urdf, SELF_COLLISION_PAIRS)
    assert rho.shape == (len(SELF_COLLISION_PAIRS), 6)
    names = list(SELF_COLLISION_PAIRS)
    # Only joints between the two links count: link 2 vs hand ignores joints 1 and 2.
    i = names.index(("mico_link_2", "mico_link_hand"))
    assert rho[i, 0] == 0.0 and rho[i, 1] == 0.0 and np.all(rho[i, 2:] > 0.0)
    # The farther from the joint, the larger the bound.
    assert np.all(np.diff(rho[names.index(("mico_link_base", "mico_link_hand"))]) < 0)


@pytest.mark.parametrize("step", [0.003, 0.02])
def test_schedule_matches_every_tick_checks(arm: MicoArm, step: float) -> None:
    rng = np.random.default_rng(int(step * 1000))
    monitor = SelfCollisionMonitor(arm=arm)
    mismatches = collisions = 0
    for _ in range(12):
        q = rng.uniform(LOWER, UPPER)
        monitor.reset()
        v = rng.normal(size=6) * step
        for _ in range(150):
            if rng.random() < 0.05:
                v = rng.normal(size=6) * step
            if rng.random() < 0.01:  # a teleport (reset / replanning flip)
                q = rng.uniform(LOWER, UPPER)
            q = np.clip(q + v, LOWER, UPPER)
            arm.set_q(q)
            got = monitor.check()
            want = arm.self_collision()
            mismatches += got != want
            collisions += want
    assert mismatches == 0
    if step > 0.01:
        assert collisions > 0  # the walk does reach self-collisions
    assert monitor.queries < len(SELF_COLLISION_PAIRS) * monitor.calls


def test_distance_bound_is_conservative(arm: MicoArm) -> None:
    """Pair distances never shrink faster than Σ|Δq_j|·ρ_j (the schedule's premise)."""
    rho = motion_bounds(arm.urdf, SELF_COLLISION_PAIRS)
    arm.ee_pose()
    links = [(arm.link_index[a], arm.link_index[b]) for a, b in SELF_COLLISION_PAIRS]
    rng = np.random.default_rng(1)

    def distances() -> np.ndarray:
        arm.ee_pose()
        out = []
        for a, b in links:
            pts = pybullet.getClosestPoints(
                arm.body, arm.body, 1.0, a, b, physicsClientId=arm.client._client
            )
            out.append(min(p[8] for p in pts))
        return np.array(out)

    for _ in range(200):
        q = rng.uniform(LOWER, UPPER)
        arm.set_q(q)
        d0 = distances()
        dq = rng.normal(size=6) * 0.05
        arm.set_q(np.clip(q + dq, LOWER, UPPER))
        moved = rho @ np.abs(np.clip(q + dq, LOWER, UPPER) - q)
        d1 = distances()
        ok = d0 <= 0.0
        assert np.all(ok | (d1 >= d0 - moved - 1e-6))
