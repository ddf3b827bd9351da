"""The shared workspace both domains run in (`docs/domains.md` §2.1): the goal placement regions.

The L-shaped table carries two rectangular goal regions. Teleoperation places its two goals in
region 0 (its θ clip box, `docs/domains.md` §3.1); the collaboration places its three goals in
either region (§4.1), repaired into them by the MIQP (§4.2), and its surrogate regulariser uses
the distance to the nominal rectangles (§5). The generic geometry (:class:`Rect`,
:class:`RegionSet`) and the solver live in :mod:`sasgen.repair`, which knows no domain; the
purely visual geometry of the replays (tables, plates) lives in
:mod:`sasgen.domains.tabletop.layout`.
"""

from __future__ import annotations

from sasgen.repair.regions import Rect, RegionSet

__all__ = [
    "PLACEMENT_REGION_CENTERS",
    "PLACEMENT_REGION_HALF",
    "PLACEMENT_REGION_NAMES",
    "REGION_EPS",
    "placement_regions",
]

#: Centres of the two goal placement regions: 0 = side table, 1 = main table (§2.1).
PLACEMENT_REGION_CENTERS: tuple[tuple[float, float], ...] = ((0.6, 0.05), (0.218, 0.626))
#: Half sizes (x, y) of both regions before the MIQP shrink (§2.1).
PLACEMENT_REGION_HALF: tuple[float, float] = (0.08, 0.13)
#: Names of the regions, in index order.
PLACEMENT_REGION_NAMES: tuple[str, ...] = ("side_table", "main_table")
#: Shrink of the region half sizes inside the MIQP (§2.1, §4.2).
REGION_EPS: float = 1e-6


def placement_regions(*, eps: float = REGION_EPS) -> RegionSet:
    """The two goal placement regions of `docs/domains.md` §2.1, half sizes shrunk by ``eps``.

    Region 0 = side table (x ∈ [0.52, 0.68], y ∈ [−0.08, 0.18]); region 1 = main table
    (x ∈ [0.138, 0.298], y ∈ [0.496, 0.756]); ``eps = 1e-6`` as in the MIQP (§4.2). Pass
    ``eps=0`` for the nominal rectangles (surrogate regulariser, §5).
    """
    rects = tuple(
        Rect.from_center(center=c, half=PLACEMENT_REGION_HALF, shrink=eps)
        for c in PLACEMENT_REGION_CENTERS
    )
    return RegionSet(rects=rects, names=PLACEMENT_REGION_NAMES)
