"""Plugins named by a dotted class path: the one loader of the domains and the algorithms.

A config node names its class by ``_target_`` (Hydra's convention): the dotted path
``module.Class`` of a class inside this package or in any importable module (`docs/extending.md`
§2, §5). The class declares the schema of the node's settings (``settings_schema``, a
dataclass), which types the node when the config is validated: an unknown key, a wrong-typed or
a missing value fails there, naming ``<node>.<key>``. Nothing here knows which plugins exist.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sasgen.config import ConfigError
from sasgen.quiet import preserve_logging

__all__ = ["plain", "plugin_class", "typed_settings"]


def plain(cfg: Any) -> dict:
    """A config node (a DictConfig, a settings dataclass or a mapping) as a plain dict."""
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True)
    return dict(cfg)


def plugin_class(target: Any, *, key: str, base: type, what: str) -> type:
    """The class at the dotted path ``target``: a subclass of ``base``.

    Args:
        target: ``module.Class`` (a config node's ``_target_``).
        key: The config key that holds it, for the messages (``domain._target_``).
        base: The class it must subclass.
        what: How the messages name the plugin (``domain``, ``algorithm``).

    Raises:
        ConfigError: On ``key`` when ``target`` is no dotted path, cannot be imported, or does
            not name a subclass of ``base``.
    """
    if not target or not isinstance(target, str) or "." not in target:
        raise ConfigError(f"invalid config: {key}: must name the {what}'s class "
                          f"(module.Class), got {target!r}")
    module, _, name = target.rpartition(".")
    try:
        with preserve_logging(f"importing {module}"):
            cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"invalid config: {key}: cannot import {target!r} ({exc}); is its "
                          "module installed or on PYTHONPATH?") from exc
    if not (isinstance(cls, type) and issubclass(cls, base)):
        public = {"sasgen.domains.base": "sasgen.domains"}.get(base.__module__, base.__module__)
        raise ConfigError(f"invalid config: {key}: {target!r} is not a "
                          f"{public}.{base.__qualname__} subclass")
    return cls


def typed_settings(schema: type, cfg: Any, *, key: str) -> DictConfig:
    """``cfg`` typed by ``schema`` (its defaults filled in, its enums and numbers converted).

    Args:
        schema: The settings dataclass (a plugin's ``settings_schema``).
        cfg: The config node.
        key: The node's key, for the messages (``domain``, ``algo``).

    Raises:
        ConfigError: On an unknown key, a wrong-typed or missing value, naming ``<key>.<key>``.
    """
    try:
        typed = OmegaConf.merge(OmegaConf.structured(schema), plain(cfg))
        missing = sorted(OmegaConf.missing_keys(typed))
    except OmegaConfBaseException as exc:
        sub = getattr(exc, "full_key", None) or "?"
        text = str(exc).strip().splitlines()[0]
        raise ConfigError(f"invalid config: {key}.{sub}: {text}") from exc
    if missing:
        raise ConfigError(f"invalid config: {key}.{missing[0]}: missing value")
    return typed
