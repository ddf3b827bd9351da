"""The Kinova MICO arm shared by both domains (`docs/domains.md` §2.2, §2.3).

.. autosummary::

    MicoArm
    TwistSolution
    bounded_lstsq
    scipy_bounded_lstsq
"""

from sasgen.domains.robot.kinematics import (
    BASE_POSITION,
    DT,
    Q0,
    SELF_COLLISION_PAIRS,
    MicoArm,
    TwistSolution,
    bounded_lstsq,
    scipy_bounded_lstsq,
    urdf_path,
)

__all__ = [
    "BASE_POSITION",
    "DT",
    "Q0",
    "SELF_COLLISION_PAIRS",
    "MicoArm",
    "TwistSolution",
    "bounded_lstsq",
    "scipy_bounded_lstsq",
    "urdf_path",
]
