"""World geometry shown by the replays (`docs/domains.md` §2.1): tables, plates, placement regions.

Purely visual: the simulation itself only uses the goal placement regions (repair / clipping) and
the robot. Boxes are ``(centre (x, y, z), half extents (x, y, z))`` in the world frame.
"""

from __future__ import annotations

import dataclasses

from sasgen.domains.assistance import GOAL_Z
from sasgen.domains.robot.kinematics import BASE_POSITION
from sasgen.domains.workspace import PLACEMENT_REGION_CENTERS, PLACEMENT_REGION_HALF

__all__ = [
    "BASE_POSITION",
    "Box",
    "GOAL_HALF",
    "GOAL_Z",
    "HUMAN_RADIUS",
    "MAIN_TABLE",
    "PLACEMENT_REGIONS",
    "SIDE_TABLE",
    "WAYPOINT_RADIUS",
    "WORKSPACE_PLATES",
]


@dataclasses.dataclass(frozen=True)
class Box:
    """An axis-aligned box.

    Attributes:
        name: Label.
        center: ``(x, y, z)``.
        half: Half extents ``(x, y, z)``.
    """

    name: str
    center: tuple[float, float, float]
    half: tuple[float, float, float]

    @property
    def xy_bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)``."""
        (cx, cy, _), (hx, hy, _) = self.center, self.half
        return cx - hx, cx + hx, cy - hy, cy + hy


#: Main table top (x ∈ [−0.3005, 0.4405], y ∈ [−0.6758, 1.1758], top z = 0.865).
MAIN_TABLE = Box("main table", (0.07, 0.25, 0.844), (0.3705, 0.92575, 0.021))
#: Side table top (x ∈ [0.45, 0.85], y ∈ [−0.675, 0.325], top z = 0.866); the two form the L.
SIDE_TABLE = Box("side table", (0.65, -0.175, 0.845), (0.2, 0.5, 0.021))
#: Blue workspace plates ``ws1`` (main table) and ``ws2`` (side table).
WORKSPACE_PLATES = (
    Box("ws1", (0.22, 0.625, 0.86), (0.13, 0.18, 0.021)),
    Box("ws2", (0.595, 0.05, 0.86), (0.13, 0.18, 0.021)),
)
#: Goal placement regions: 0 = side table, 1 = main table.
PLACEMENT_REGIONS = tuple(
    Box(f"region {i}", (cx, cy, GOAL_Z), (PLACEMENT_REGION_HALF[0], PLACEMENT_REGION_HALF[1], 0.0))
    for i, (cx, cy) in enumerate(PLACEMENT_REGION_CENTERS)
)
#: Rendered goal cube half extent (goal_box scaled by 0.8).
GOAL_HALF = 0.032
#: Human hand sphere radius (collaboration).
HUMAN_RADIUS = 0.07
#: Teleop waypoint marker radius.
WAYPOINT_RADIUS = 0.015
