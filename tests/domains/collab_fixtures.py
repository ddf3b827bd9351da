"""Collaboration test helpers: DomainConfig nodes built in code (values of conf/domain/collab*).

Kept out of ``conftest.py`` (owned by the teleop/robot tests); test modules import from here
and define their own fixtures with :func:`make_domain`.
"""

from __future__ import annotations

import copy
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sasgen.config import DomainConfig

#: Collaboration I (`domains.md` §4, `search.md` §1.2; conf/domain/collab1.yaml).
COLLAB1_VALUES: dict[str, Any] = {
    "name": "collab1",
    "kind": "collab",
    "solution_dim": 9,
    "x0": [0.0] * 9,
    "sigma0": 1.0,
    "map_elites": {"x0": [0.0, 0.6, 0.05] * 3, "sigma": [0.1], "batch_size": 30},
    "final_archive": {"dims": [27, 65], "ranges": [[0.05, 0.32], [0.35, 1.0]]},
    "search_archive": {
        "dims": [27, 65, 2, 2, 2],
        "ranges": [[0.05, 0.32], [0.35, 1.0]] + [[-0.16, 0.16]] * 3,
        "learning_rate": 0.1,
        "threshold_min": 0.0,
    },
    "downsample_dims": [9, 13, 1, 1, 1],
    "objective_norm": 100.0,
    "objective_range": [0.0, 100.0],
    "reg_coeff": 1.0,
    "occupancy_channels": 2,
    "collab": {"measures": "dist_gp", "objective": "time", "human_search": False},
}

#: Collaboration II overrides (path length x total wait time).
COLLAB2_OVERRIDES: dict[str, Any] = {
    "name": "collab2",
    "final_archive": {"dims": [20, 50], "ranges": [[1.0, 5.0], [0.0, 5.0]]},
    "search_archive": {
        "dims": [20, 50, 2, 2, 2],
        "ranges": [[1.0, 5.0], [0.0, 5.0]] + [[-0.16, 0.16]] * 3,
    },
    "downsample_dims": [10, 25, 1, 1, 1],
    "collab": {"measures": "path_overlap"},
}

#: Human-policy-search overrides (App. G.2, §4.11).
HUMAN_OVERRIDES: dict[str, Any] = {
    "name": "collab1_human",
    "solution_dim": 11,
    "x0": [0.0] * 9 + [3.0, 1.0],
    "map_elites": {"x0": [0.0, 0.6, 0.05] * 3 + [3.0, 1.0]},
    "collab": {"human_search": True},
}


def collab_config(*overrides: dict[str, Any]) -> DictConfig:
    """A typed DomainConfig: the schema merged with the collab1 values and the overrides."""
    nodes = [OmegaConf.create(copy.deepcopy(o)) for o in overrides]
    return OmegaConf.merge(OmegaConf.structured(DomainConfig), COLLAB1_VALUES, *nodes)


def make_domain(*overrides: dict[str, Any]):
    from sasgen.domains.collab import CollabDomain

    return CollabDomain(cfg=collab_config(*overrides))
