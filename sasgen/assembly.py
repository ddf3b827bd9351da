"""The assembly of a run: the one module above the plugins that composes what a run needs.

Layers, lowest first: :mod:`sasgen.config` (schemas, :class:`~sasgen.config.ConfigError` and
plain value checks; it imports no other sasgen package), the plugins and the services they use
(:mod:`sasgen.domains`, :mod:`sasgen.algorithms`, :mod:`sasgen.eval`, :mod:`sasgen.tracking`,
...), then this module, which alone knows how they fit together, then :mod:`sasgen.run`, which
executes an :class:`Assembly`, and ``python -m sasgen``.

Two steps, so that the command line rejects a bad config before any work starts (the baselines
validate without torch; looking up SAS / DSAS imports pyribs and torch, and building the domain
imports its simulator):

1. :func:`validate` checks every value in order, building the domain (its constructor checks
   its own settings) and looking up the algorithm class on the way; it returns them as a
   :class:`Validated`, whose config has the domain node typed by the domain's schema.
2. :func:`assemble` takes that (or a config, which it validates), sizes the job's threads,
   checks the run folder or the checkpoint to resume, and builds the algorithm; the
   :class:`Assembly` it returns builds the evaluator when the run opens it.

The domain is built once per process on the way to a run (evaluation workers build their own
from the typed settings, :mod:`sasgen.eval.worker`).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig, open_dict

from sasgen.config import (
    ConfigError,
    check_algo_settings,
    check_eval_settings,
    check_resume,
    check_run_settings,
    check_search_settings,
    check_tracking_settings,
    choice,
    require,
    surrogate_settings,
)

if TYPE_CHECKING:
    from sasgen.algorithms.base import SearchAlgorithm
    from sasgen.domains.base import Domain
    from sasgen.eval.base import Evaluator

__all__ = ["Assembly", "Validated", "assemble", "build_algorithm", "validate"]

log = logging.getLogger("sasgen")


@dataclasses.dataclass(frozen=True)
class Validated:
    """A config that passed :func:`validate`, with what validating it built.

    Attributes:
        cfg: A copy of the config whose ``domain`` and ``algo`` nodes are typed by their
            classes' schemas (the schemas' defaults and enums, and the domain's derived search
            settings, included): the logged params, ``config.yaml`` and the checkpoint's
            fingerprint show every setting.
        domain: The domain, built from those settings.
        algorithm_class: The class ``algo._target_`` names.
    """

    cfg: DictConfig
    domain: Domain
    algorithm_class: type[SearchAlgorithm]


def validate(cfg: Any, *, check_services: bool = False) -> Validated:
    """Checks every value before any work starts: bad input fails fast, with the key named.

    The order: the top-level settings, the device, the domain (typed by its own schema and
    built: its constructor checks its own values) and its search settings, the algorithm's
    class, its settings typed by its own schema and those every algorithm has, the surrogate
    (checked even where no algorithm reads it), the values of the algorithm's own settings
    (:meth:`~sasgen.algorithms.base.SearchAlgorithm.check_config`), the evaluator, tracking,
    the folder to resume, and last the services.

    Args:
        cfg: The composed config.
        check_services: Also check that the tracking server and the Dask scheduler answer,
            within a few seconds each (:mod:`sasgen.tracking.checks`, :mod:`sasgen.eval.checks`).

    Returns:
        The typed config, the built domain and the algorithm class.

    Raises:
        ConfigError: naming the offending key and the allowed values.
    """
    check_run_settings(cfg)
    if choice(cfg.device) == "cuda":
        import torch

        require(torch.cuda.is_available(), "device", "cuda requested but no GPU is available")
    from sasgen.algorithms.registry import algorithm_class
    from sasgen.domains import build_domain

    domain = build_domain(cfg.domain)  # types the settings, runs the domain's own checks
    check_search_settings(domain.settings, domain)
    algo_cls = algorithm_class(cfg.algo)
    algo = algo_cls.settings(cfg.algo)  # typed by the algorithm's own schema
    check_algo_settings(algo)
    if cfg.get("surrogate") is not None:
        surrogate_settings(cfg.surrogate)  # checked even where no algorithm reads it
    typed = cfg.copy()
    with open_dict(typed):
        typed.domain = domain.settings
        typed.algo = algo
    algo_cls.check_config(typed, domain)
    e = cfg.eval
    check_eval_settings(e)
    t = cfg.tracking
    check_tracking_settings(t)
    if cfg.resume:
        check_resume(cfg.resume)
    if check_services:
        from sasgen.eval.checks import check_scheduler
        from sasgen.tracking.checks import check_tracking_server

        if t.enabled:
            check_tracking_server(str(t.uri))
        check_scheduler(e)
        if e.get("cluster") is not None:
            import shutil

            require(shutil.which("sbatch") is not None, "eval.cluster",
                    "slurm submits the workers with sbatch, which is not on PATH here")
    return Validated(cfg=typed, domain=domain, algorithm_class=algo_cls)


def build_algorithm(cfg: DictConfig, domain: Domain) -> SearchAlgorithm:
    """The search algorithm ``cfg.algo._target_`` names (:mod:`sasgen.algorithms.registry`),
    built from ``cfg`` (its ``algo`` node typed here if it is not yet) for ``domain``."""
    from sasgen.algorithms.registry import algorithm_class

    cls = algorithm_class(cfg.algo)
    cfg = cfg.copy()
    with open_dict(cfg):
        cfg.algo = cls.settings(cfg.algo)
    return cls.from_config(cfg, domain)


@dataclasses.dataclass
class Assembly:
    """Everything one run needs, built once: what :func:`sasgen.run.run` executes.

    Attributes:
        cfg: The validated config, its domain node typed (:attr:`Validated.cfg`).
        domain: The domain.
        algorithm: The search algorithm, built for ``domain`` (on resume: with the
            checkpoint's state loaded).
        output_dir: The run folder (on resume: the resumed run's).
        fingerprint: The config's checkpoint fingerprint
            (:func:`sasgen.checkpoint.config_fingerprint`).
        run_id: The tracked run a resumed run continues (``None`` for a new run).
        threads: The job's thread share (:mod:`sasgen.threads`), applied.
        threads_source: Where that number came from.
    """

    cfg: DictConfig
    domain: Domain
    algorithm: SearchAlgorithm
    output_dir: Path
    fingerprint: str
    run_id: str | None
    threads: int
    threads_source: str

    def build_evaluator(self) -> Evaluator:
        """The evaluator ``eval`` names. A Dask evaluator starts its cluster when it is built,
        so the run builds it once, inside its own error handling (a context manager)."""
        from sasgen.eval import build_evaluator

        return build_evaluator(self.cfg.eval, self.cfg.domain, threads=self.threads,
                               domain=self.domain)


def assemble(cfg: Any, *, output_dir: str | os.PathLike, launcher: Any = None,
             check_services: bool = True) -> Assembly:
    """Composes a run: validates ``cfg`` (unless it is a :class:`Validated` already), applies
    the job's threads, checks the run folder, and builds the algorithm once.

    Args:
        cfg: The composed config, or what :func:`validate` returned for it.
        output_dir: Where the run writes everything (Hydra's runtime output dir); a resumed
            run writes into its own folder (``resume``).
        launcher: The Hydra launcher config of a multirun job; sizes the job's thread pools
            (:mod:`sasgen.threads`).
        check_services: For a plain config: also check that the services answer
            (:func:`validate`).

    Raises:
        ConfigError: On a bad value, or a new run in a folder that already holds one.
        CheckpointError: On a checkpoint of another config or version (``resume``).
    """
    from sasgen.checkpoint import config_fingerprint, load_checkpoint
    from sasgen.threads import apply_threads, job_threads

    checked = cfg if isinstance(cfg, Validated) else validate(cfg, check_services=check_services)
    cfg, domain = checked.cfg, checked.domain
    threads, threads_source = job_threads(cfg.get("threads"), launcher=launcher)
    apply_threads(threads)
    if domain.derived_settings:
        log.info("%s: search settings derived from the domain's facts (docs/extending.md §3): "
                 "%s", domain.name, ", ".join(f"domain.{k}" for k in domain.derived_settings))
    fingerprint = config_fingerprint(cfg)
    output_dir = Path(output_dir)
    run_id = None
    if cfg.resume:
        output_dir = Path(str(cfg.resume))
        state = load_checkpoint(output_dir, fingerprint=fingerprint)
        algo = checked.algorithm_class.from_config(cfg, domain)
        algo.load_state_dict(state["algo"])
        run_id = state.get("run_id")
        log.info("resuming %s at iteration %d (%d evaluations done)", output_dir, algo.itr,
                 algo.evals)
    else:
        used = [n for n in ("checkpoint.pkl", "metrics.jsonl", "DONE") if (output_dir / n).exists()]
        if used:
            raise ConfigError(
                f"invalid config: hydra.run.dir: {output_dir} already holds a run "
                f"({', '.join(used)}); refusing to mix two runs in one folder (resume it with "
                "resume=<dir>, or choose another folder)")
        algo = checked.algorithm_class.from_config(cfg, domain)
    return Assembly(cfg=cfg, domain=domain, algorithm=algo, output_dir=output_dir,
                    fingerprint=fingerprint, run_id=run_id, threads=threads,
                    threads_source=threads_source)
