"""Typed settings of the report commands and the ``key=value`` command-line parser.

The report commands (``python -m sasgen.report``, ``python -m sasgen.report.surrogate_table``)
and the inspect commands (``python -m sasgen.inspect.replay``, ``python -m
sasgen.inspect.explore``, whose settings are :mod:`sasgen.inspect.config`'s) take Hydra-style
``key=value`` arguments, read by the parser here. They are not Hydra apps: Hydra would treat
``experiment=<name>`` as the ``conf/experiment/`` config group of the main app and rejects
comma values such as ``cell=3,40`` outside multirun. Instead each command
has a structured schema (a dataclass, as in :mod:`sasgen.config`) that holds its defaults; the
matching section of ``conf/report.yaml`` (site overrides, empty as shipped) and then the
arguments are merged on top with OmegaConf: a mistyped key or a wrong-typed value fails with a
message naming the key.
"""

from __future__ import annotations

import dataclasses
import sys
import typing
from pathlib import Path
from typing import Any, List, TypeVar

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

__all__ = [
    "CONF_FILE",
    "ReportConfig",
    "SurrogateTableConfig",
    "KEY_ALIASES",
    "UsageError",
    "parse_args",
]

#: Defaults file of the report commands (one section per command).
CONF_FILE = Path(__file__).resolve().parents[1] / "conf" / "report.yaml"

T = TypeVar("T")


#: Keys the commands also take under a run's name for them: ``tracking.uri=`` (the key of
#: ``python -m sasgen``) is ``tracking_uri=``, so one key names the store everywhere.
KEY_ALIASES: dict[str, str] = {"tracking.uri": "tracking_uri"}


class UsageError(ValueError):
    """A bad command line (unknown key, wrong type, missing required value)."""


@dataclasses.dataclass
class RunSelection:
    """Which runs a report command reads (fields shared by the report commands)."""

    experiment: str = "???"
    tracking_uri: str = "sqlite:///mlflow.db"
    out: str | None = None
    domains: List[str] = dataclasses.field(default_factory=list)
    algos: List[str] = dataclasses.field(default_factory=list)
    group_by: List[str] = dataclasses.field(default_factory=list)
    # Presentation order of the domains that are there (the rest follow alphabetically); the
    # paper's order is a site setting in conf/report.yaml.
    domain_order: List[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class ReportConfig(RunSelection):
    """``python -m sasgen.report``: tables, curves, heatmaps and tests of an MLflow experiment.

    Attributes:
        experiment: MLflow experiment name; several comma-separated names pool their runs (the
            report run is logged to the first).
        tracking_uri: MLflow tracking URI.
        out: Output folder (default ``reports/<first experiment>``).
        domains: Only these domains (empty: all), in this order.
        domain_order: The order of the domains in tables and figures when ``domains`` is
            empty (the rest alphabetically).
        algos: Only these algorithms (empty: all), in this order.
        group_by: Extra run params that split groups, e.g. ``[domain.reg_coeff]`` (G.3).
        grid_points: Points of the common evaluation grid of the curves.
        heatmap_run: Which run of a group shows its archive: ``first_seed`` or ``best``.
        heatmap_scale: Shared colour scale per domain: ``range`` (the domain's objective range)
            or ``data`` (min/max over the plotted archives).
        alpha: Significance level marked in the test table.
        pool_budgets: Average runs of different budgets in one group (default false: each
            budget is its own group); either way a warning names the runs of mixed budgets.
        log_to_mlflow: Also log everything as artifacts of a new ``report`` run.
        target: Time-to-target QD-scores (empty: no time-to-target section): a number
            (``8915``), a group's mean final QD-score per domain (``cma_mae``) or its mean
            QD-score at N evaluations (``cma_mae@3000``); several as ``target=[cma_mae,8915]``
            (:mod:`sasgen.report.time_to_target`).
        at_evals: Real-evaluation budgets N at which the QD-score, coverage and normalized
            QD-score are tabled and tested inside longer runs (empty: none;
            :mod:`sasgen.report.at_evals`), e.g. ``at_evals=[1000,2000]``.
    """

    grid_points: int = 200
    heatmap_run: str = "first_seed"
    heatmap_scale: str = "range"
    alpha: float = 0.05
    pool_budgets: bool = False
    log_to_mlflow: bool = True
    target: List[str] = dataclasses.field(default_factory=list)
    at_evals: List[int] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class SurrogateTableConfig(RunSelection):
    """``python -m sasgen.report.surrogate_table``: cross-run surrogate errors (paper Table 1).

    Attributes:
        experiment: MLflow experiment name(s), comma-separated.
        tracking_uri: MLflow tracking URI.
        out: Output folder (default ``reports/<first experiment>``).
        domains: Only these domains (empty: all).
        algos: Only these algorithms (empty: every algorithm whose runs have a surrogate).
        group_by: Extra run params that split groups.
        device: Torch device of the predictions (``cpu``, ``cuda``, ``auto``).
        batch_size: Prediction batch size (DSAGE's ``prediction_plots.py`` used 1000).
        log_to_mlflow: Also log the tables as artifacts of a new ``report`` run.
    """

    device: str = "cpu"
    batch_size: int = 1000
    log_to_mlflow: bool = True


def _string_fields(schema: type) -> set[str]:
    """Top-level fields typed ``str`` / ``Optional[str]`` (their values are kept verbatim)."""
    hints = typing.get_type_hints(schema)
    out = set()
    for f in dataclasses.fields(schema):
        tp = hints[f.name]
        if tp is str or (typing.get_origin(tp) is typing.Union and str in typing.get_args(tp)):
            out.add(f.name)
    return out


def _list_fields(schema: type) -> set[str]:
    """Top-level fields typed ``List[...]`` (``algos=a,b`` is read as ``algos=[a,b]``)."""
    hints = typing.get_type_hints(schema)
    return {f.name for f in dataclasses.fields(schema)
            if typing.get_origin(hints[f.name]) in (list, List)}


def parse_args(
    schema: type[T], section: str, argv: list[str] | None = None, *, flags: tuple[str, ...] = ()
) -> DictConfig:
    """Builds a command's config: schema defaults < ``conf/report.yaml`` overrides < arguments.

    Args:
        schema: The command's dataclass.
        section: Its section of ``conf/report.yaml``.
        argv: ``key=value`` tokens (default ``sys.argv[1:]``). Values of string fields are kept
            verbatim (a run id is never read as a number); list fields also take a bare
            comma-separated value (``algos=sas,dsas``); others are parsed as YAML.
        flags: Bare tokens accepted as ``<flag>=true`` (e.g. ``best``).

    Returns:
        A struct-mode DictConfig typed by ``schema`` with every required value set.

    Raises:
        UsageError: On an unknown key, a wrong-typed value or a missing required value.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    cfg = OmegaConf.structured(schema)
    token = f"{CONF_FILE}[{section}]"
    try:
        if CONF_FILE.is_file():
            defaults = OmegaConf.load(CONF_FILE)
            if section in defaults:
                cfg = OmegaConf.merge(cfg, defaults[section])
        strings, lists = _string_fields(schema), _list_fields(schema)
        for token in argv:
            if "=" not in token:
                if token in flags:
                    token = f"{token}=true"
                else:
                    raise UsageError(f"expected key=value, got {token!r}")
            key, value = token.split("=", 1)
            key = KEY_ALIASES.get(key.lstrip("+"), key.lstrip("+"))
            if key in lists and not value.startswith("["):
                value = f"[{value}]" if value else "[]"
            if key in strings:
                OmegaConf.update(cfg, key, value if value not in ("", "null") else None,
                                 merge=False)
            else:
                cfg = OmegaConf.merge(cfg, OmegaConf.from_dotlist([f"{key}={value}"]))
    except OmegaConfBaseException as exc:
        raise UsageError(f"bad argument {token!r}: {str(exc).splitlines()[0]}") from exc
    missing = [k for k in OmegaConf.missing_keys(cfg)]
    if missing:
        raise UsageError(f"missing required argument(s): {', '.join(sorted(missing))} "
                         f"(e.g. {sorted(missing)[0]}=...)")
    OmegaConf.set_struct(cfg, True)
    return cfg


def usage(schema: type, command: str) -> str:
    """A short help text listing the keys and defaults of ``schema``."""
    from sasgen.tracking.base import flatten

    lines = [f"usage: {command} key=value ...", ""]
    cfg = OmegaConf.to_container(OmegaConf.structured(schema))
    names = {v: k for k, v in KEY_ALIASES.items()}
    for key, value in flatten(cfg).items():
        shown = "(required)" if value == "???" else ("null" if value is None else value)
        lines.append(f"  {key}={shown}" + (f"   (also {names[key]}=)" if key in names else ""))
    return "\n".join(lines)


def experiments_of(cfg: Any) -> list[str]:
    """The experiment names of a comma-separated ``experiment`` value."""
    return [e.strip() for e in str(cfg.experiment).split(",") if e.strip()]


def print_written(files: Any, run_id: str | None) -> None:
    """The report commands' shared tail: the files written and the run they were logged to."""
    for f in files:
        print(f"  wrote {f}")
    if run_id:
        print(f"  logged as run {run_id} (artifacts report/)")


def run_command(
    argv: list[str] | None,
    *,
    schema: type,
    section: str,
    doc: str | None,
    command: str,
    build: Any,
    errors: tuple[type[BaseException], ...] = (UsageError, LookupError, ValueError),
    flags: tuple[str, ...] = (),
) -> tuple[DictConfig, Any] | int:
    """The report commands' shared skeleton: ``--help``, logging, parse, build.

    Returns ``(cfg, outcome)``, or an exit status when the command ends early (0 after
    ``--help``, 2 after one of ``errors``, printed as ``error: ...``).
    """
    import logging

    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help", "help") for a in argv):
        print(doc)
        print(usage(schema, command))
        return 0
    logging.basicConfig(level=logging.INFO, format="[%(name)s] %(message)s")
    try:
        cfg = parse_args(schema, section, argv, flags=flags)
        return cfg, build(cfg)
    except errors as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
