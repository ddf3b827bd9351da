"""Collaboration test helpers: DomainConfig nodes built in code (values of conf/domain/collab*).

Kept out of ``conftest.py`` (owned by the teleop/robot tests); test modules import from here
and define their own fixtures with :func:`make_domain`.
"""

from __future__ import annotations

import copy
from typing import Any

from omegaconf import DictConfig, OmegaConf
from support import domain_values

from sasgen.config import DomainConfig

#: Collaboration I (`docs/domains.md` §4, `docs/algorithms.md` §2.2; conf/domain/collab1.yaml).
COLLAB1_VALUES: dict[str, Any] = domain_values("collab1")

#: Collaboration II overrides (path length x total wait time).
COLLAB2_OVERRIDES: dict[str, Any] = domain_values("collab2")

#: Human-policy-search overrides (App. G.2, §4.11).
HUMAN_OVERRIDES: dict[str, Any] = domain_values("collab1_human")


def collab_config(*overrides: dict[str, Any]) -> DictConfig:
    """A typed DomainConfig: the schema merged with the collab1 values and the overrides."""
    nodes = [OmegaConf.create(copy.deepcopy(o)) for o in overrides]
    return OmegaConf.merge(OmegaConf.structured(DomainConfig), COLLAB1_VALUES, *nodes)


def make_domain(*overrides: dict[str, Any]):
    from sasgen.domains.collab import CollabDomain

    return CollabDomain(cfg=collab_config(*overrides))
