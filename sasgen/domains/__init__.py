"""Scenario domains: the interface (:mod:`sasgen.domains.base`) and the plugin loader.

A domain is named by the ``_target_`` of its config (``conf/domain/<name>.yaml``): the dotted
path of a :class:`Domain` subclass, inside this package (the paper's teleoperation and
collaboration domains) or in any importable module (`docs/extending.md`), loaded by
:mod:`sasgen.plugins` like an algorithm. Nothing here knows which domains exist.
"""

from __future__ import annotations

from typing import Any

from omegaconf import MISSING, DictConfig

from sasgen.config.errors import require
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
from sasgen.plugins import plain, plugin_class, typed_settings
from sasgen.quiet import preserve_logging

#: The public API of a domain plugin (`docs/extending.md`): the interface and its facts,
#: ``MISSING`` (a setting the YAML must give) and ``require`` (a setting's check).
__all__ = ["MISSING", "ArchiveSpec", "Domain", "DomainSettings", "EpisodeOutcome", "Measure",
           "Objective", "Parameter", "ScenarioError", "ScenarioResult", "build_domain",
           "domain_class", "domain_settings", "require"]


def domain_class(cfg: Any) -> type[Domain]:
    """The :class:`Domain` subclass named by ``cfg._target_`` (:func:`sasgen.plugins.plugin_class`,
    the loader the algorithms share).

    Raises:
        ConfigError: On ``domain._target_`` when it is missing, cannot be imported, or does
            not name a Domain subclass.
    """
    return plugin_class(plain(cfg).get("_target_"), key="domain._target_", base=Domain,
                        what="domain")


def domain_settings(cfg: Any) -> DictConfig:
    """``cfg`` typed by its domain's own schema (:attr:`Domain.settings_schema`), an old run's
    keys upgraded first (:meth:`Domain.upgrade_settings`).

    Raises:
        ConfigError: On an unknown key, a wrong-typed or missing value, naming
            ``domain.<key>``.
    """
    cls = domain_class(cfg)
    return typed_settings(cls.settings_schema, cls.upgrade_settings(plain(cfg)), key="domain")


def build_domain(cfg: Any) -> Domain:
    """Builds the domain of a ``domain`` config node (a DictConfig, dict or settings object).

    The search settings the config leaves out are derived from the domain's facts
    (:meth:`Domain.derive_search_settings`); ``domain.settings`` holds them all.

    Raises:
        ConfigError: On a bad ``_target_`` or a bad setting (the domain checks its own values).
    """
    if isinstance(cfg, Domain):
        return cfg
    typed = domain_settings(cfg)
    cls = domain_class(typed)
    with preserve_logging(f"building {cls.__name__}"):
        domain = cls(cfg=typed)
    domain.derive_search_settings()  # the search settings the YAML left out (null)
    return domain
