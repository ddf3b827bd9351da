"""What the report needs to know about a run's domain, read from its composed config.

:func:`objective_label` is the one place that says what a domain's objective is and in which
unit; the run heatmaps, the report heatmaps and the replay figures all take their colour-bar
and axis labels from it. :func:`episode_outcome` states how a replayed episode ended.
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Mapping
from typing import Any

from omegaconf import DictConfig, OmegaConf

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

#: Episode caps when a config does not say (teleop 10 s, collaboration 100 s; paper Sec. 5).
_DEFAULT_MAX_TIME = {"teleop": 10.0, "collab": 100.0}


def objective_label(kind: str, *, objective: str = "time", max_time: float | None = None) -> str:
    """What a domain's objective measures, with its unit (colour bars, axes, captions).

    Args:
        kind: Domain kind, ``teleop`` or ``collab``.
        objective: Collaboration objective: ``time`` (team completion time) or
            ``team_performance`` (max_time − completion time, App. I).
        max_time: The episode cap in seconds (default 10 s teleop, 100 s collaboration).

    Raises:
        ValueError: On an unknown kind or collaboration objective.
    """
    if kind not in _DEFAULT_MAX_TIME:
        raise ValueError(f"domain kind must be 'teleop' or 'collab', got {kind!r}")
    cap = float(_DEFAULT_MAX_TIME[kind] if max_time is None else max_time)
    if kind == "teleop":
        return f"time to reach the goal (s; {cap:g} = never reached)"
    if objective == "time":
        return f"team completion time (s; {cap:g} = timed out)"
    if objective == "team_performance":
        return f"{cap:g} s − team completion time (s)"
    raise ValueError(f"collaboration objective must be 'time' or 'team_performance', "
                     f"got {objective!r}")


def _get(cfg: Any, dotted: str, default: Any = None) -> Any:
    node = cfg
    for part in dotted.split("."):
        if isinstance(node, Mapping) or hasattr(node, "get"):
            node = node.get(part, None)
        else:
            node = getattr(node, part, None)
        if node is None:
            return default
    return node


def _name(value: Any) -> str:
    """A config value as text (an enum member of a structured config by its name)."""
    return str(getattr(value, "name", value))


def objective_label_of(domain_cfg: Any) -> str:
    """:func:`objective_label` of a domain config (``cfg.domain``: ``kind``, ``teleop.max_time``,
    ``collab.objective``, ``collab.max_time``)."""
    kind = _name(_get(domain_cfg, "kind", ""))
    objective = _name(_get(domain_cfg, "collab.objective", "time"))
    return objective_label(kind, objective=objective, max_time=_get(domain_cfg, f"{kind}.max_time"))


@dataclasses.dataclass
class EpisodeOutcome:
    """How an episode ended.

    Attributes:
        status: ``reached_goal`` (teleop), ``completed`` (collaboration: both agents done),
            ``timed_out`` or ``failed`` (the simulation did not run to the end).
        time: Episode time in seconds (the cap when it timed out; nan when it failed).
        max_time: The episode cap in seconds.
        text: One line for titles, e.g. ``reached the goal at 4.35 s``.
    """

    status: str
    time: float
    max_time: float
    text: str


def episode_outcome(kind: str, result: Any, *, max_time: float | None = None) -> EpisodeOutcome:
    """The outcome of a simulated scenario (a :class:`~sasgen.domains.ScenarioResult`).

    Teleop episodes end when the robot reaches the user's goal (``info["reached_goal"]``,
    objective = that time) or at the cap; collaboration episodes end when both agents are done
    (``info["time"]``) or time out (``info["timed_out"]``).

    Args:
        kind: Domain kind, ``teleop`` or ``collab``.
        result: The scenario result.
        max_time: The episode cap (default 10 s teleop, 100 s collaboration).

    Raises:
        ValueError: On an unknown kind.
    """
    if kind not in _DEFAULT_MAX_TIME:
        raise ValueError(f"domain kind must be 'teleop' or 'collab', got {kind!r}")
    cap = float(_DEFAULT_MAX_TIME[kind] if max_time is None else max_time)
    if not getattr(result, "ok", False):
        reason = getattr(result, "reason", "") or "unknown"
        return EpisodeOutcome("failed", float("nan"), cap, f"simulation failed ({reason})")
    info = dict(result.info or {})
    if kind == "teleop":
        t = float(result.objective)
        if info.get("reached_goal", t < cap):
            return EpisodeOutcome("reached_goal", t, cap, f"reached the goal at {t:.2f} s")
        return EpisodeOutcome("timed_out", cap, cap,
                              f"timed out at {cap:g} s: the robot never reached the goal")
    t = float(info.get("time", result.objective))
    if info.get("timed_out", t >= cap):
        return EpisodeOutcome("timed_out", cap, cap,
                              f"timed out at {cap:g} s: the goals were not all done")
    return EpisodeOutcome("completed", t, cap, f"both agents done at {t:.2f} s")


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
