"""What the report needs to know about a run's domain, read from its composed config.

Every fact comes from the domain itself (:class:`~sasgen.domains.Domain`), built from the run's
``config/config.yaml`` artifact; when that artifact is missing, the params give the archive
layout and the report shows plain measure names.
"""

from __future__ import annotations

import dataclasses
import logging
import tempfile
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sasgen.report.runs import RunRecord, download_artifact

__all__ = ["DomainInfo", "domain_info", "run_config"]

log = logging.getLogger("sasgen")


@dataclasses.dataclass
class DomainInfo:
    """A domain as configured for one run.

    Attributes:
        name: Domain config name.
        label: Its title (``domain.label``; the name when not set).
        measure_names: Final-archive measure names.
        measure_labels: Axis labels of the measures, with their units.
        dims: Final-archive cells per measure.
        ranges: Final-archive ``(low, high)`` per measure.
        objective_range: ``(min, max)`` objective.
        objective_norm: N (the surrogate learns objective / N).
        objective_label: What the objective is, with its unit.
        objective_unit: The objective's unit (``Objective.unit``; empty: none, or a run that
            logged no ``facts.objective_unit`` and whose domain cannot be built here).
        domain: The built :class:`~sasgen.domains.Domain` (None when the config artifact is
            missing and the info came from the params).
    """

    name: str
    label: str
    measure_names: tuple[str, ...]
    dims: tuple[int, ...]
    ranges: tuple[tuple[float, float], ...]
    objective_range: tuple[float, float]
    objective_norm: float
    domain: Any = None
    objective_label: str = "objective"
    measure_labels: tuple[str, ...] = ()
    objective_unit: str = ""


def run_config(client, run_id: str) -> DictConfig:
    """The run's composed, resolved config (artifact ``config/config.yaml``)."""
    with tempfile.TemporaryDirectory(prefix="sasgen-report-") as tmp:
        return OmegaConf.load(download_artifact(client, run_id, "config/config.yaml", tmp))


def domain_info(client, run: RunRecord) -> DomainInfo:
    """Builds the run's domain from its config artifact (params as a fallback).

    Args:
        client: An ``MlflowClient``.
        run: The run.
    """
    try:
        cfg = run_config(client, run.run_id)
    except FileNotFoundError:
        cfg = None
    if cfg is not None:
        from sasgen.config import ConfigError
        from sasgen.domains import build_domain

        try:
            domain = build_domain(cfg.domain)
        except ConfigError as exc:
            # A laptop reading a cluster's store: the domain's module is not installed here.
            # Everything the tables, curves and time to target need was logged (facts.*).
            log.warning("%s: the domain's code is not available here (%s); the report reads "
                        "its facts from the runs' MLflow params, and skips only what needs the "
                        "domain's code", run.domain, str(exc).splitlines()[0])
            return _from_params(run)
        spec = domain.final_archive
        return DomainInfo(name=domain.name, label=domain.label,
                          measure_names=tuple(domain.measure_names),
                          measure_labels=tuple(m.axis_label for m in domain.measures),
                          dims=tuple(spec.dims), ranges=tuple(spec.ranges),
                          objective_range=domain.objective_range,
                          objective_norm=float(domain.objective_norm), domain=domain,
                          objective_label=domain.objective.axis_label,
                          objective_unit=domain.objective.unit)
    return _from_params(run)


def _from_params(run: RunRecord) -> DomainInfo:
    """The domain's info from the run's params: the archive layout, and the domain's facts
    (``facts.measures``, ``facts.objective``, ``facts.objective_unit``;
    :func:`sasgen.run.domain_facts`) where logged,
    else plain measure names."""
    dims = tuple(int(d) for d in run.param("domain.final_archive.dims"))
    ranges = tuple((float(lo), float(hi)) for lo, hi in run.param("domain.final_archive.ranges"))
    labels = run.param("facts.measures")
    if labels and len(labels) >= len(dims):
        labels = tuple(str(x) for x in labels[: len(dims)])
        names = tuple(x.split(":", 1)[0].strip() for x in labels)
    else:
        names = labels = tuple(f"measure {i + 1}" for i in range(len(dims)))
    return DomainInfo(name=run.domain, label=str(run.param("domain.label", "") or run.domain),
                      measure_names=names, measure_labels=labels, dims=dims, ranges=ranges,
                      objective_range=run.objective_range,
                      objective_norm=float(run.param("domain.objective_norm", 1.0)),
                      objective_label=str(run.param("facts.objective", "") or "objective"),
                      objective_unit=str(run.params.get("facts.objective_unit", "")))
