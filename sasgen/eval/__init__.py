"""Where scenarios are evaluated: in a child process, in process, or on Dask distributed
(`docs/libraries.md` §6).

Algorithms only see :class:`Evaluator`; they never know where scenarios run. The factory
:func:`build_evaluator` lives here, above the evaluators it builds.
"""

from __future__ import annotations

from typing import Any

from sasgen.eval.base import Evaluator
from sasgen.eval.local import LocalEvaluator, SerialEvaluator  # noqa: F401 (deprecated name)

__all__ = ["Evaluator", "LocalEvaluator", "build_evaluator"]


def _cluster_settings(eval_cfg: Any) -> dict[str, Any]:
    """The ``eval.cluster`` job settings (none without a cluster: the schema's defaults)."""
    cluster = eval_cfg.get("cluster")
    if cluster is None:
        return {}
    keys = ("jobs", "cores", "memory", "walltime", "queue", "wait_s")
    return {"cluster": str(cluster), **{k: eval_cfg[k] for k in keys}}


def build_evaluator(eval_cfg: Any, domain_cfg: Any, *, threads: int = 1,
                    domain: Any = None) -> Evaluator:
    """Builds the evaluator named by ``eval_cfg.kind`` (``local`` or ``dask``).

    Args:
        eval_cfg: The ``eval`` config.
        domain_cfg: The domain config.
        threads: The job's thread share: ``eval=local`` runs that many child processes
            unless ``eval.n_workers`` says otherwise.
        domain: The domain this process built from ``domain_cfg`` (the run's), which
            ``eval.isolation=none`` evaluates with; other processes build their own.
    """
    kind = str(eval_cfg.kind)  # an EvalKind, checked when the config is composed
    if kind == "local":
        n = eval_cfg.n_workers
        return LocalEvaluator(
            domain_cfg=domain_cfg,
            timeout_s=float(eval_cfg.timeout_s),
            timeout_retry_factor=float(eval_cfg.timeout_retry_factor),
            isolation=eval_cfg.isolation,
            chunk_size=int(eval_cfg.chunk_size),
            workers=int(n) if n is not None else max(1, int(threads)),
            domain=domain,
        )
    if kind == "dask":
        from sasgen.eval.dask import DaskEvaluator

        return DaskEvaluator(
            domain_cfg=domain_cfg,
            address=eval_cfg.address,
            scheduler_file=eval_cfg.scheduler_file,
            n_workers=eval_cfg.n_workers,
            chunk_size=int(eval_cfg.chunk_size),
            timeout_s=float(eval_cfg.timeout_s),
            dashboard=bool(eval_cfg.dashboard),
            host=str(eval_cfg.host),
            **_cluster_settings(eval_cfg),
        )
    raise ValueError(f"eval.kind must be one of ['local', 'dask'], got {kind!r}")
