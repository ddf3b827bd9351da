"""The algorithm plugins: ``algo._target_`` names the class that runs a config.

An algorithm is named the way a domain is: by the dotted path of its class (``module.Class``)
in its ``conf/algo/<name>.yaml``, inside this package or in any importable module, loaded by
:func:`sasgen.plugins.plugin_class`, the loader the domains share (`docs/extending.md` §5).
The class declares the schema of its settings (:attr:`SearchAlgorithm.settings_schema`), which
types the ``algo`` node when the config is validated. Nothing here needs to be told of an
algorithm; :data:`BUILTINS` lists the package's own, in the order of the reports, with the
labels the reports give them.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig

from sasgen.config.errors import ConfigError
from sasgen.plugins import plain, plugin_class

if TYPE_CHECKING:
    from sasgen.algorithms.base import SearchAlgorithm

__all__ = ["BUILTINS", "BUILTIN_ALGORITHMS", "BuiltinAlgorithm", "algorithm_class",
           "algorithm_settings", "builtin_algorithm_classes"]


@dataclasses.dataclass(frozen=True)
class BuiltinAlgorithm:
    """One of the package's own algorithms, as the reports name it without importing it.

    Attributes:
        name: Its config name (``conf/algo/<name>.yaml``; a run's ``algo`` tag).
        target: Its class (``algo._target_``).
        label: The class's :attr:`~sasgen.algorithms.base.SearchAlgorithm.label`, restated
            here so that a report names a run that logged no ``facts.algo_label`` without
            importing the class (pyribs, torch); tests/algorithms/test_registry.py checks
            that they agree.
    """

    name: str
    target: str
    label: str


#: The built-in algorithms in the order the reports list them (the paper's; each class's
#: ``report_rank`` is its place here): the one table of their names, classes and labels.
BUILTINS = (
    BuiltinAlgorithm("dsas", "sasgen.algorithms.surrogate_assisted.DSAS", "DSAS"),
    BuiltinAlgorithm("sas", "sasgen.algorithms.surrogate_assisted.SAS", "SAS"),
    BuiltinAlgorithm("cma_mae", "sasgen.algorithms.model_free.CMAMAE", "CMA-MAE"),
    BuiltinAlgorithm("map_elites", "sasgen.algorithms.model_free.MapElites", "MAP-Elites"),
    BuiltinAlgorithm("random", "sasgen.algorithms.model_free.RandomSearch", "Random Search"),
)
#: The built-in algorithms' classes, in the order of :data:`BUILTINS`.
BUILTIN_ALGORITHMS = tuple(b.target for b in BUILTINS)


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
