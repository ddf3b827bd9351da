"""Fixtures for the domain tests: DomainConfig nodes built in code, one domain per module."""

from __future__ import annotations

from typing import Any

import pytest
from omegaconf import DictConfig, OmegaConf

from sasgen.config import DomainConfig

#: Paper teleoperation settings (`domains.md` §3, the values of conf/domain/teleop.yaml).
TELEOP_VALUES: dict[str, Any] = {
    "name": "teleop",
    "kind": "teleop",
    "solution_dim": 9,
    "x0": [0.6, 0.05, 0.6, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
    "sigma0": 0.01,
    "map_elites": {
        "x0": [0.6, 0.05, 0.6, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
        "sigma": [0.01] * 4 + [0.005] * 5,
        "batch_size": 20,
    },
    "final_archive": {"dims": [25, 100], "ranges": [[0.0, 0.32], [0.0, 0.112]]},
    "search_archive": {
        "dims": [25, 100],
        "ranges": [[0.0, 0.32], [0.0, 0.112]],
        "learning_rate": 0.1,
        "threshold_min": 0.0,
    },
    "downsample_dims": [5, 20],
    "objective_norm": 10.0,
    "objective_range": [0.0, 10.0],
    "reg_coeff": 1.0,
    "occupancy_channels": 1,
    "teleop": {
        "method": "shared_autonomy",
        "max_time": 10.0,
        "waypoint_start": [0.41, 0.05],
        "num_waypoints": 5,
    },
}

#: Policy-blending overrides (App. G.1): 20 s limit.
BLEND_OVERRIDES: dict[str, Any] = {
    "name": "teleop_blend",
    "objective_range": [0.0, 20.0],
    "teleop": {"method": "blend", "max_time": 20.0},
}


def teleop_config(**overrides: Any) -> DictConfig:
    """A typed DomainConfig for teleop: the schema merged with the paper values + overrides."""
    return OmegaConf.merge(
        OmegaConf.structured(DomainConfig), TELEOP_VALUES, OmegaConf.create(overrides)
    )


@pytest.fixture
def make_teleop_config():
    """The :func:`teleop_config` factory (test modules cannot import conftest)."""
    return teleop_config


@pytest.fixture(scope="module")
def teleop_domain():
    from sasgen.domains.teleop import TeleopDomain

    return TeleopDomain(cfg=teleop_config())


@pytest.fixture(scope="module")
def blend_domain():
    from sasgen.domains.teleop import TeleopDomain

    return TeleopDomain(cfg=teleop_config(**BLEND_OVERRIDES))


@pytest.fixture(scope="module")
def mico_arm():
    from sasgen.domains.robot import MicoArm

    return MicoArm()
