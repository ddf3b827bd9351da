"""Scenario repair: MIQP placement of square objects in rectangular regions (paper App. C).

See :mod:`sasgen.repair.miqp` for the formulation and :mod:`sasgen.repair.regions` for the
region geometry; the domains' regions are in :mod:`sasgen.domains.workspace`.
"""

from sasgen.repair.miqp import (
    DEFAULT_HALF_SIZE,
    DEFAULT_NODE_LIMIT,
    DEFAULT_SAFETY_TIME_LIMIT_S,
    GLOBAL_BOUNDS,
    MIQPRepair,
    RepairResult,
    check_configuration,
    repair_by_enumeration,
)
from sasgen.repair.regions import Rect, RegionSet

__all__ = [
    "DEFAULT_HALF_SIZE",
    "DEFAULT_NODE_LIMIT",
    "DEFAULT_SAFETY_TIME_LIMIT_S",
    "GLOBAL_BOUNDS",
    "MIQPRepair",
    "RepairResult",
    "check_configuration",
    "repair_by_enumeration",
    "Rect",
    "RegionSet",
]
