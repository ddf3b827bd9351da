"""Plain value checks of a composed config's sections (one line naming the key).

Each function checks the values of one section against fixed rules, or against facts it is
given (:func:`check_search_settings` takes the built domain); none builds, imports or reaches
anything of sasgen. The coordinator that runs them in order, builds the domain (whose
constructor checks its own values with :func:`require`), looks up the algorithm and asks the
services is :func:`sasgen.assembly.validate`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

from sasgen.config.errors import ConfigError, finite, require
from sasgen.config.schemas import SurrogateConfig, SurrogateKind, choice

__all__ = ["SURROGATE_CONF_DIR", "ConfigError", "check_algo_settings", "check_archive",
           "check_cluster", "check_eval_settings", "check_resume", "check_run_settings",
           "check_search_settings", "check_tracking_settings", "check_tracking_uri", "finite",
           "require", "surrogate_settings"]

def check_archive(key: str, arch: Any, *, soft: bool) -> None:
    dims, ranges = list(arch.dims), [list(r) for r in arch.ranges]
    require(len(dims) > 0, f"{key}.dims", "must list at least one measure")
    require(all(int(d) > 0 for d in dims), f"{key}.dims", f"must be positive, got {dims}")
    require(len(ranges) == len(dims), f"{key}.ranges",
             f"needs one [low, high] per dim ({len(dims)}), got {len(ranges)}")
    for i, r in enumerate(ranges):
        require(len(r) == 2 and r[0] < r[1], f"{key}.ranges[{i}]", f"must be [low, high], got {r}")
    if soft:
        lr = arch.learning_rate
        require(lr is not None and 0.0 < lr <= 1.0, f"{key}.learning_rate",
                 f"must be in (0, 1], got {lr}")
        require(arch.threshold_min is not None, f"{key}.threshold_min",
                 "must be set for a CMA-MAE archive")


SURROGATE_CONF_DIR = Path(__file__).resolve().parents[1] / "conf" / "surrogate"
"""The surrogate choices' YAML files: each holds its model's architecture (the paper's)."""


def surrogate_settings(cfg: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The complete surrogate config as a plain dict, checked: the one place of its rules.

    Layers, lowest first: the :class:`SurrogateConfig` schema (training and inference defaults),
    ``conf/surrogate/<model>.yaml`` (the model's architecture; ``model`` defaults to
    ``occupancy``), then ``cfg`` itself, which may be partial (tests and benchmarks build models
    from a few keys) or a whole composed block. Enum values come back as strings.

    Args:
        cfg: A mapping or DictConfig of surrogate settings; ``None`` = the occupancy surrogate.

    Returns:
        Every surrogate setting, with the enums as their names.

    Raises:
        ConfigError: On an unknown key, a wrong-typed or unknown value, a missing architecture
            value or an out-of-range number, naming the key.
    """
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    if isinstance(cfg, DictConfig):
        user: Any = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    else:
        user = {} if cfg is None else cfg
    model = choice(user.get("model") or SurrogateKind.occupancy)
    require(model in SurrogateKind.__members__, "surrogate.model",
             f"must be one of {list(SurrogateKind.__members__)}, got {model!r}")
    base = OmegaConf.load(SURROGATE_CONF_DIR / f"{model}.yaml")
    base.pop("defaults", None)
    try:
        merged = OmegaConf.merge(OmegaConf.structured(SurrogateConfig), base, user)
        missing = sorted(OmegaConf.missing_keys(merged))
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "?"
        raise ConfigError(f"invalid config: surrogate.{key}: {str(exc).splitlines()[0]}") from exc
    require(not missing, f"surrogate.{missing[0] if missing else ''}", "missing value")
    out = OmegaConf.to_container(merged, resolve=True, enum_to_str=True)
    for block in ("occupancy", "predictor") if model == "occupancy" else ("mlp",):
        require(out["architecture"][block] is not None, f"surrogate.architecture.{block}",
                 f"the {model} surrogate needs this block")
    train, inf = out["training"], out["inference"]
    for key in ("epochs", "occ_epochs", "pred_epochs", "min_steps"):
        v = train[key]
        require(v is None or v >= 0, f"surrogate.training.{key}", f"must be >= 0, got {v}")
    for key in ("steps", "occ_steps"):
        v = train[key]
        require(v is None or v >= 1, f"surrogate.training.{key}",
                f"must be >= 1 or null (the epoch rule), got {v}")
    require(0.0 <= train["new_share"] <= 1.0, "surrogate.training.new_share",
            f"must be in [0, 1], got {train['new_share']}")
    require(0.0 <= train["holdout"] < 1.0, "surrogate.training.holdout",
            f"must be in [0, 1), got {train['holdout']}")
    require(train["holdout"] == 0.0 or train["steps"] is not None, "surrogate.training.holdout",
            "early stopping needs a fixed step budget (surrogate.training.steps): its steps "
            "are the caps")
    for key in ("holdout_every", "holdout_patience"):
        require(train[key] >= 1, f"surrogate.training.{key}", f"must be >= 1, got {train[key]}")
    for key in ("lr", "occ_lr", "pred_lr"):
        v = train[key]
        require(v is None or v > 0, f"surrogate.training.{key}", f"must be > 0, got {v}")
    require(train["batch_size"] >= 2, "surrogate.training.batch_size",
             f"must be >= 2 (BatchNorm needs 2 rows), got {train['batch_size']}")
    require(inf["max_batch"] > 0, "surrogate.inference.max_batch", "must be > 0")
    return out


def check_run_settings(cfg: Any) -> None:
    """The top-level run settings: ``budget``, ``seed``, ``threads``."""
    require(int(cfg.budget) > 0, "budget", f"must be > 0, got {cfg.budget}")
    require(int(cfg.seed) >= 0, "seed", f"must be >= 0, got {cfg.seed}")
    threads = cfg.get("threads")
    require(threads is None or int(threads) >= 1, "threads",
            f"must be >= 1 or null (the CPUs the job has), got {threads}")


def check_algo_settings(a: Any) -> None:
    """The ``algo`` settings every algorithm has (its own are its class's
    :meth:`~sasgen.algorithms.base.SearchAlgorithm.check_config`)."""
    require(a.num_emitters > 0, "algo.num_emitters", f"must be > 0, got {a.num_emitters}")
    require(a.batch_size > 0, "algo.batch_size", f"must be > 0, got {a.batch_size}")


def check_eval_settings(e: Any) -> None:
    """The ``eval`` settings (where evaluations run), ``eval.cluster``'s included."""
    require(e.chunk_size > 0, "eval.chunk_size", "must be > 0")
    require(finite(e.timeout_s) and e.timeout_s >= 0, "eval.timeout_s",
            "must be >= 0 (0 disables the limit)")
    require(finite(e.timeout_retry_factor) and e.timeout_retry_factor >= 0,
            "eval.timeout_retry_factor", "must be >= 0 (0: no retry past eval.timeout_s)")
    require(e.n_workers is None or e.n_workers >= 1, "eval.n_workers",
            f"must be >= 1 or null (the CPUs the job has), got {e.n_workers}")
    require(bool(e.get("host")), "eval.host", "must name an interface, e.g. 127.0.0.1")
    if e.get("cluster") is not None:
        check_cluster(e)


def check_tracking_settings(t: Any) -> None:
    """The ``tracking`` settings (the store's address, not whether its server answers)."""
    require(bool(str(t.experiment).strip()), "tracking.experiment", "must not be empty")
    require(t.run_name is None or bool(str(t.run_name).strip()), "tracking.run_name",
            "must not be empty (null = <algo>-<domain>-s<seed>)")
    if t.enabled:
        check_tracking_uri(str(t.uri))


def check_resume(resume: Any) -> None:
    """``resume=DIR``: a run folder with a checkpoint."""
    run_dir = Path(str(resume))
    require(run_dir.is_dir(), "resume", f"no run directory {run_dir}")
    require((run_dir / "checkpoint.pkl").is_file(), "resume",
            f"{run_dir} has no checkpoint.pkl (was it started with checkpoint=false?)")


def check_cluster(e: Any) -> None:
    """``eval.cluster`` (workers as SLURM jobs) and its job settings."""
    import re

    from dask.utils import parse_bytes

    require(choice(e.kind) == "dask", "eval.cluster",
            f"starts Dask workers: needs eval=dask (eval.kind is {choice(e.kind)})")
    for key in ("address", "scheduler_file"):
        require(not e.get(key), "eval.cluster",
                f"starts its own scheduler; it conflicts with eval.{key}={e.get(key)} "
                "(set one of them)")
    require(e.n_workers is None, "eval.n_workers",
            "is the LocalCluster's; with eval.cluster the workers are eval.jobs x eval.cores")
    require(e.jobs >= 1, "eval.jobs", f"must be >= 1 (SLURM jobs), got {e.jobs}")
    require(e.cores >= 1, "eval.cores", f"must be >= 1 (workers per job), got {e.cores}")
    try:
        mem = parse_bytes(str(e.memory))
    except ValueError:
        mem = 0
    require(mem > 0, "eval.memory", f"must be a size per job such as 2GB, got {e.memory!r}")
    require(bool(re.fullmatch(r"(\d+-)?\d+(:\d\d){0,2}", str(e.walltime))), "eval.walltime",
            f"must be a SLURM time limit such as 01:00:00 or 1-00:00:00, got {e.walltime!r}")
    require(e.queue is None or bool(str(e.queue).strip()), "eval.queue",
            "must name a partition (null: the cluster's default)")
    require(finite(e.wait_s) and e.wait_s > 0, "eval.wait_s",
            f"must be > 0 (seconds to wait for the workers), got {e.wait_s}")


def check_search_settings(d: Any, domain: Any) -> None:
    """The domain-dependent search settings every domain has (:class:`DomainSettings`),
    against the domain's own facts (θ dimension, archives)."""
    n = domain.solution_dim
    require(len(d.x0) == n, "domain.x0", f"needs {n} values (θ of {domain.name}), got {len(d.x0)}")
    require(all(finite(v) for v in d.x0), "domain.x0", "must be finite")
    me = d.map_elites
    require(len(me.x0) == n, "domain.map_elites.x0", f"needs {n} values, got {len(me.x0)}")
    require(all(finite(v) for v in me.x0), "domain.map_elites.x0", "must be finite")
    require(len(me.sigma) in (1, n), "domain.map_elites.sigma",
            f"needs 1 or {n} values, got {len(me.sigma)}")
    require(all(finite(v) and v > 0 for v in me.sigma), "domain.map_elites.sigma",
            f"must be > 0, got {list(me.sigma)}")
    require(me.batch_size > 0, "domain.map_elites.batch_size", "must be > 0")
    require(finite(d.sigma0) and d.sigma0 > 0, "domain.sigma0", f"must be > 0, got {d.sigma0}")
    domain.theta_scale  # noqa: B018 - ConfigError on bounds that `range` cannot scale
    require(finite(d.objective_norm) and d.objective_norm > 0, "domain.objective_norm",
            "must be > 0")
    require(finite(d.reg_coeff) and d.reg_coeff >= 0, "domain.reg_coeff",
            f"must be a finite number >= 0, got {d.reg_coeff}")
    check_archive("domain.final_archive", d.final_archive, soft=False)
    check_archive("domain.search_archive", d.search_archive, soft=True)
    fdim, sdim = len(d.final_archive.dims), len(d.search_archive.dims)
    require(fdim == len(domain.measures), "domain.final_archive.dims",
            f"{domain.name} has {len(domain.measures)} measures, got {fdim} dims")
    require(sdim == len(domain.search_measure_names), "domain.search_archive.dims",
            f"{domain.name} has {len(domain.search_measure_names)} search measures "
            f"(the final ones first), got {sdim} dims")
    require(len(d.downsample_dims) == sdim, "domain.downsample_dims",
            f"needs one value per search-archive dim ({sdim}), got {len(d.downsample_dims)}")
    for i, (a, b) in enumerate(zip(d.search_archive.dims, d.downsample_dims)):
        require(0 < b <= a, f"domain.downsample_dims[{i}]", f"must be in [1, {a}], got {b}")


_TRACKING_SCHEMES = ("sqlite", "http", "https", "postgresql", "mysql", "mssql", "databricks")


def check_tracking_uri(uri: str) -> None:
    scheme = urlparse(uri).scheme.split("+")[0]
    require(scheme in _TRACKING_SCHEMES, "tracking.uri",
             f"unsupported scheme {scheme or '(none)'!r} in {uri!r}; use sqlite:///mlflow.db, "
             "http(s)://host:port or a database URI (file stores are not supported by MLflow 3)")
    if scheme == "sqlite":
        path = uri[len("sqlite:///"):] if uri.startswith("sqlite:///") else ""
        if path and path != ":memory:":
            parent = Path(path).expanduser().resolve().parent
            require(parent.is_dir(), "tracking.uri",
                     f"the folder {parent} of the sqlite store does not exist (sasgen creates "
                     "no folders outside the run's own)")
