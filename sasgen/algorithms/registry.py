"""The algorithm plugins: ``algo._target_`` names the class that runs a config.

An algorithm is named the way a domain is: by the dotted path of its class (``module.Class``)
in its ``conf/algo/<name>.yaml``, inside this package or in any importable module, loaded by
:func:`sasgen.plugins.plugin_class`, the loader the domains share (`docs/extending.md` §5).
The class declares the schema of its settings (:attr:`SearchAlgorithm.settings_schema`), which
types the ``algo`` node when the config is validated. Nothing here needs to be told of an
algorithm; :data:`BUILTIN_ALGORITHMS` lists the package's own, in the order of the reports.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig

from sasgen.config.errors import ConfigError
from sasgen.plugins import plain, plugin_class

if TYPE_CHECKING:
    from sasgen.algorithms.base import SearchAlgorithm

__all__ = ["BUILTIN_ALGORITHMS", "algorithm_class", "algorithm_settings",
           "builtin_algorithm_classes"]

#: The built-in algorithms' classes, in the order the reports list them (the paper's).
BUILTIN_ALGORITHMS = (
    "sasgen.algorithms.surrogate_assisted.DSAS",
    "sasgen.algorithms.surrogate_assisted.SAS",
    "sasgen.algorithms.model_free.CMAMAE",
    "sasgen.algorithms.model_free.MapElites",
    "sasgen.algorithms.model_free.RandomSearch",
)


def _target(cfg: Any) -> Any:
    if isinstance(cfg, str):
        return cfg
    values = plain(cfg)
    if "_target_" not in values and values.get("kind") is not None:
        raise ConfigError(
            f"invalid config: algo.kind: an algorithm is named by algo._target_ now, the dotted "
            f"path of its class (module.Class), as a domain is; got kind={values['kind']!r} "
            "(docs/extending.md §5)")
    return values.get("_target_")


def algorithm_class(cfg: Any) -> type[SearchAlgorithm]:
    """The :class:`~sasgen.algorithms.base.SearchAlgorithm` subclass an ``algo`` node names
    (its ``_target_``), or the one at a dotted path.

    Raises:
        ConfigError: On ``algo._target_`` when it is missing, cannot be imported, or does not
            name a SearchAlgorithm subclass (on ``algo.kind``, the key it replaced).
    """
    from sasgen.algorithms.base import SearchAlgorithm

    return plugin_class(_target(cfg), key="algo._target_", base=SearchAlgorithm,
                        what="algorithm")


def algorithm_settings(cfg: Any) -> DictConfig:
    """The ``algo`` node typed by its class's schema (:attr:`SearchAlgorithm.settings_schema`).

    Raises:
        ConfigError: On a bad ``_target_``, an unknown key, a wrong-typed or missing value,
            naming ``algo.<key>``.
    """
    return algorithm_class(cfg).settings(cfg)


def builtin_algorithm_classes() -> list[type[SearchAlgorithm]]:
    """The classes of :data:`BUILTIN_ALGORITHMS` (importing them: pyribs, torch)."""
    return [algorithm_class(path) for path in BUILTIN_ALGORITHMS]
