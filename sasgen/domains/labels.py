"""What a domain's objective means, in which unit, and how an episode ended.

:func:`objective_label` is the one place that says what a domain's objective is and in which
unit (paper Sec. 5: teleop, time to reach the goal; collaboration, team completion time or,
App. I, team performance); the run heatmaps, the report heatmaps, the replay figures and the
scenario explorer take their colour-bar and axis labels from it. :func:`episode_outcome` states
how a simulated episode ended.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

__all__ = ["EpisodeOutcome", "episode_outcome", "objective_label", "objective_label_of"]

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
