"""Scenario domains: the interface (:mod:`sasgen.domains.base`) and the plugin loader.

A domain is named by the ``_target_`` of its config (``conf/domain/<name>.yaml``): the dotted
path of a :class:`Domain` subclass, inside this package (the paper's teleoperation and
collaboration domains) or in any importable module (`docs/extending.md`). Nothing here knows
which domains exist.
"""

from __future__ import annotations

import importlib
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sasgen.config.validation import ConfigError, require
from sasgen.domains.base import (
    ArchiveSpec,
    Domain,
    DomainSettings,
    EpisodeOutcome,
    Measure,
    Objective,
    Parameter,
    ScenarioError,
    ScenarioResult,
)
from sasgen.quiet import preserve_logging

#: The public API of a domain plugin (`docs/extending.md`): the interface and its facts,
#: ``MISSING`` (a setting the YAML must give) and ``require`` (a setting's check).
__all__ = ["MISSING", "ArchiveSpec", "Domain", "DomainSettings", "EpisodeOutcome", "Measure",
           "Objective", "Parameter", "ScenarioError", "ScenarioResult", "build_domain",
           "domain_class", "domain_settings", "require"]


def _plain(cfg: Any) -> dict:
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    if isinstance(cfg, DomainSettings):
        return OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True)
    return dict(cfg)


def domain_class(cfg: Any) -> type[Domain]:
    """The :class:`Domain` subclass named by ``cfg._target_``.

    Raises:
        ConfigError: On ``domain._target_`` when it is missing, cannot be imported, or does
            not name a Domain subclass.
    """
    target = _plain(cfg).get("_target_")
    if not target or not isinstance(target, str) or "." not in target:
        raise ConfigError("invalid config: domain._target_: must name the domain's class "
                          f"(module.Class), got {target!r}")
    module, _, name = target.rpartition(".")
    try:
        with preserve_logging(f"importing {module}"):
            cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"invalid config: domain._target_: cannot import {target!r} ({exc}); "
                          "is its module installed or on PYTHONPATH?") from exc
    if not (isinstance(cls, type) and issubclass(cls, Domain)):
        raise ConfigError(f"invalid config: domain._target_: {target!r} is not a "
                          "sasgen.domains.Domain subclass")
    return cls


def domain_settings(cfg: Any) -> DictConfig:
    """``cfg`` typed by its domain's own schema (:attr:`Domain.settings_schema`).

    Raises:
        ConfigError: On an unknown key, a wrong-typed or missing value, naming
            ``domain.<key>``.
    """
    return _typed(domain_class(cfg), cfg)


def _typed(cls: type[Domain], cfg: Any) -> DictConfig:
    try:
        typed = OmegaConf.merge(OmegaConf.structured(cls.settings_schema), _plain(cfg))
        missing = sorted(OmegaConf.missing_keys(typed))
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "?"
        text = str(exc).strip().splitlines()[0]
        raise ConfigError(f"invalid config: domain.{key}: {text}") from exc
    if missing:
        raise ConfigError(f"invalid config: domain.{missing[0]}: missing value")
    return typed


def build_domain(cfg: Any) -> Domain:
    """Builds the domain of a ``domain`` config node (a DictConfig, dict or settings object).

    The search settings the config leaves out are derived from the domain's facts
    (:meth:`Domain.derive_search_settings`); ``domain.settings`` holds them all.

    Raises:
        ConfigError: On a bad ``_target_`` or a bad setting (the domain checks its own values).
    """
    if isinstance(cfg, Domain):
        return cfg
    cls = domain_class(cfg)
    typed = _typed(cls, cfg)
    with preserve_logging(f"building {cls.__name__}"):
        domain = cls(cfg=typed)
    domain.derive_search_settings()  # the search settings the YAML left out (null)
    return domain
