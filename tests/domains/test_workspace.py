"""The shared workspace's goal placement regions (`docs/domains.md` §2.1)."""

from __future__ import annotations

import numpy as np
import pytest

from sasgen.domains import teleop
from sasgen.domains.collab import domain as collab_domain
from sasgen.domains.workspace import placement_regions


def test_placement_regions_match_spec() -> None:
    regions = placement_regions()
    r0, r1 = regions
    np.testing.assert_allclose(r0.as_array(), [0.52 + 1e-6, 0.68 - 1e-6, -0.08 + 1e-6, 0.18 - 1e-6])
    np.testing.assert_allclose(
        r1.as_array(), [0.138 + 1e-6, 0.298 - 1e-6, 0.496 + 1e-6, 0.756 - 1e-6]
    )
    assert regions.names == ("side_table", "main_table")
    nominal = placement_regions(eps=0.0)
    assert nominal[0].xmin == pytest.approx(0.52) and nominal[1].ymax == pytest.approx(0.756)
    assert regions.region_of(np.array([[0.6, 0.05], [0.2, 0.6], [0.4, 0.3]])).tolist() == [0, 1, -1]


def test_centres_are_point_symmetric_about_the_robot_base() -> None:
    """§2.1: both centres are 0.3456 m from the base, on opposite sides of it."""
    from sasgen.domains.robot.kinematics import BASE_POSITION

    base = np.asarray(BASE_POSITION[:2])
    c0, c1 = (r.center for r in placement_regions(eps=0.0))
    assert np.linalg.norm(c0 - base) == pytest.approx(0.3456, abs=5e-4)
    assert np.linalg.norm(c1 - base) == pytest.approx(np.linalg.norm(c0 - base), abs=1e-3)


def test_teleop_clip_box_is_region_0() -> None:
    """Teleoperation writes region 0's bounds as the spec does (0.68, not 0.6 + 0.08, which
    rounds one ulp lower: keeping the literal keeps every archive bit for bit); this guards the
    two against drifting apart."""
    x0, x1, y0, y1 = placement_regions(eps=0.0)[0].as_array()
    assert teleop.GOAL_X == pytest.approx((x0, x1), abs=1e-12)
    assert teleop.GOAL_Y == pytest.approx((y0, y1), abs=1e-12)
    np.testing.assert_allclose(teleop.SOLUTION_LOWER[:4], [x0, y0, x0, y0], atol=1e-12)
    np.testing.assert_allclose(teleop.SOLUTION_UPPER[:4], [x1, y1, x1, y1], atol=1e-12)


def test_collab_goal_bounds_are_the_hull_of_both_regions() -> None:
    theta = collab_domain._theta(human_search=False)
    x0, x1, y0, y1 = placement_regions(eps=0.0)[0].as_array()
    u0, u1, v0, v1 = placement_regions(eps=0.0)[1].as_array()
    xs = [p for p in theta if p.name.endswith(" x")]
    ys = [p for p in theta if p.name.endswith(" y")]
    assert len(xs) == len(ys) == 3
    for p in xs:
        assert (p.lower, p.upper) == pytest.approx((min(x0, u0), max(x1, u1)), abs=1e-12)
    for p in ys:
        assert (p.lower, p.upper) == pytest.approx((min(y0, v0), max(y1, v1)), abs=1e-12)
