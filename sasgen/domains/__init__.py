"""Scenario domains (paper App. D): shared control teleoperation and shared workspace collaboration."""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, OmegaConf

from sasgen.config import DomainConfig, DomainKind
from sasgen.domains.base import ArchiveSpec, Domain, ScenarioError, ScenarioResult

__all__ = ["ArchiveSpec", "Domain", "ScenarioError", "ScenarioResult", "build_domain"]


def as_domain_config(cfg: Any) -> DictConfig:
    """Returns a typed DomainConfig node from a DictConfig, a dict or a DomainConfig."""
    schema = OmegaConf.structured(DomainConfig)
    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_container(cfg, resolve=True)
    return OmegaConf.merge(schema, cfg)


def build_domain(cfg: Any) -> Domain:
    """Builds the domain named by ``cfg.kind`` (``teleop`` or ``collab``)."""
    cfg = as_domain_config(cfg)
    kind = DomainKind(cfg.kind)
    if kind is DomainKind.teleop:
        from sasgen.domains.teleop import TeleopDomain

        return TeleopDomain(cfg=cfg)
    from sasgen.domains.collab import CollabDomain

    return CollabDomain(cfg=cfg)
