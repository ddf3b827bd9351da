"""What the report needs to know about a run's domain, read from its composed config.

The objective's meaning and unit (:func:`objective_label`) and how an episode ended
(:func:`episode_outcome`) are the domains' own knowledge (:mod:`sasgen.domains.labels`); they
are re-exported here for the report commands.
"""

from __future__ import annotations

import dataclasses
import tempfile
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sasgen.domains.labels import (
    EpisodeOutcome,
    episode_outcome,
    objective_label,
    objective_label_of,
)
from sasgen.report.runs import RunRecord, download_artifact

__all__ = [
    "DomainInfo",
    "EpisodeOutcome",
    "domain_info",
    "episode_outcome",
    "objective_label",
    "objective_label_of",
    "run_config",
]

@dataclasses.dataclass
class DomainInfo:
    """A domain as configured for one run.

    Attributes:
        name: Domain config name.
        kind: ``teleop`` or ``collab``.
        measure_names: Final-archive measure names.
        dims: Final-archive cells per measure.
        ranges: Final-archive ``(low, high)`` per measure.
        objective_range: ``(min, max)`` objective.
        objective_norm: N (the surrogate learns objective / N).
        objective_label: What the objective is, with its unit (:func:`objective_label`).
        domain: The built :class:`~sasgen.domains.Domain` (None when the config artifact is
            missing and the info came from the params).
    """

    name: str
    kind: str
    measure_names: tuple[str, ...]
    dims: tuple[int, ...]
    ranges: tuple[tuple[float, float], ...]
    objective_range: tuple[float, float]
    objective_norm: float
    domain: Any = None
    objective_label: str = "objective"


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
        from sasgen.domains import build_domain

        domain = build_domain(cfg.domain)
        spec = domain.final_archive
        return DomainInfo(name=domain.name, kind=str(cfg.domain.kind),
                          measure_names=tuple(domain.measure_names), dims=tuple(spec.dims),
                          ranges=tuple(spec.ranges), objective_range=domain.objective_range,
                          objective_norm=float(domain.objective_norm), domain=domain,
                          objective_label=objective_label_of(cfg.domain))
    dims = tuple(int(d) for d in run.param("domain.final_archive.dims"))
    kind = str(run.param("domain.kind", ""))
    try:
        label = objective_label(
            kind, objective=str(run.param("domain.collab.objective", "time")),
            max_time=run.param(f"domain.{kind}.max_time"))
    except ValueError:
        label = "objective"
    ranges = tuple((float(lo), float(hi)) for lo, hi in run.param("domain.final_archive.ranges"))
    return DomainInfo(name=run.domain, kind=kind, objective_label=label,
                      measure_names=tuple(f"measure {i + 1}" for i in range(len(dims))),
                      dims=dims, ranges=ranges, objective_range=run.objective_range,
                      objective_norm=float(run.param("domain.objective_norm", 1.0)))
