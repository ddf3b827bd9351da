"""Time to target: the real evaluations and the wall time a run needs to reach a QD-score.

The paper (CoRL 2023, "Surrogate Assisted Generation of Human-Robot Interaction Scenarios",
Sec. 5) compares the final-archive QD-scores of the algorithms at equal numbers of real
evaluations. This module turns the comparison around: for a target QD-score it reports, per
group (algorithm label) and domain, how many real evaluations and how many seconds of the run's
own clock the final archive (``archive/qd_score``) needed to first reach it, so that a surrogate
that saves evaluations but costs training time is charged for that time.

Histories. Every outer iteration logs ``archive/qd_score``, ``evals/total`` and ``time/total_s``
at step = evaluations so far (``docs/algorithms.md`` §8); step 0 holds the empty archive before
the first iteration. ``time/total_s`` is the search's own clock: the sum of the outer-iteration
durations (``time/itr_s``), without checkpoint writes and MLflow logging, continued by a resumed
run; at step 0 it is 0 s by construction (no iteration has run), which is the only value this
module fills in.

Crossing rule. The archive is only known at the logged outer iterations, so a run reaches the
target at its *first logged point whose QD-score is at least the target* (equal counts); that
point's ``evals/total`` and ``time/total_s`` are the run's evaluations and seconds to target.
There is no interpolation between logged points. A run that never reaches the target is *not
reached*: it is counted in ``n total`` and left out of the means (never imputed).

Targets (``target=`` of ``python -m sasgen.report``; several as a list):

- ``8915``: a fixed QD-score, the same in every domain;
- ``cma_mae``: the mean final QD-score of the group labelled ``cma_mae`` in each domain (the
  ``qd_table`` mean);
- ``cma_mae@3000``: the mean over that group's runs with a budget of at least 3,000 of each
  run's QD-score at its last logged point with at most 3,000 evaluations (a step function: the
  archive as it stood after the last outer iteration that did not exceed 3,000 evaluations).

A name is a group label (``cma_mae (reg_coeff=0.0)``), or an algorithm with exactly one group in
the domain. A domain without the named group has no such target (a note says so); a name that
matches no group in any domain is an error.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import re
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from sasgen.report.curves import (
    GroupCurve,
    curve_colors,
    curves_frame,
    curves_on_grid,
    draw_curves,
)
from sasgen.report.runs import BUILTIN_NAMES, Group, Names, RunRecord, metric_history
from sasgen.report.stats import mean_se
from sasgen.report.tables import budget_text, markdown_table
from sasgen.viz.figures import new_figure, save_figure

__all__ = [
    "CPU_COUNT_TAG",
    "CPU_MODEL_TAG",
    "RunHistory",
    "Target",
    "TargetSpec",
    "break_even",
    "check_references",
    "collect_histories",
    "crossing_index",
    "crossings_frame",
    "first_crossing",
    "history_from_metrics",
    "machine_note",
    "parse_target",
    "plot_time_curves",
    "reference_group",
    "resolve_target",
    "resolve_targets",
    "time_curves",
    "time_curves_frame",
    "time_to_target_markdown",
    "time_to_target_table",
    "value_at",
]

log = logging.getLogger("sasgen.report")

QD_KEY = "archive/qd_score"
EVALS_KEY = "evals/total"
TIME_KEY = "time/total_s"
#: Seconds of an outer iteration spent in real evaluations (summed into a run's evaluation
#: clock for the break-even evaluation cost).
EVAL_TIME_KEY = "time/eval_s"
#: Run tags of the machine a run's times were measured on (``sasgen.run.machine_tags``); runs
#: from before they were tagged show the machine as not recorded.
CPU_MODEL_TAG = "sasgen.cpu_model"
CPU_COUNT_TAG = "sasgen.cpu_count"

_NAME_AT = re.compile(r"^(?P<name>.+?)@(?P<evals>[0-9][0-9_,]*)$")


# ---------------------------------------------------------------------------------- targets


@dataclasses.dataclass(frozen=True)
class TargetSpec:
    """One ``target=`` item, parsed.

    Attributes:
        text: The item as given (the target's name in tables and file rows).
        value: A fixed QD-score (None: named by a reference group).
        reference: The reference group's label or algorithm.
        at_evals: Evaluations at which the reference group's QD-score is read (None: final).
    """

    text: str
    value: float | None = None
    reference: str | None = None
    at_evals: int | None = None


def parse_target(text: str) -> TargetSpec:
    """Parses ``8915``, ``cma_mae`` or ``cma_mae@3000`` (see the module docstring).

    Raises:
        ValueError: On an empty item, a non-finite number or a bad ``@`` count.
    """
    text = str(text).strip()
    if not text:
        raise ValueError("target=: empty target (give a number, a group or group@evaluations)")
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is not None:
        if not math.isfinite(value):
            raise ValueError(f"target={text}: the QD-score must be finite")
        return TargetSpec(text=text, value=value)
    if "@" in text:
        m = _NAME_AT.match(text)
        if not m or not m["name"].strip():
            raise ValueError(f"target={text}: expected <group>@<evaluations>, e.g. cma_mae@3000")
        return TargetSpec(text=text, reference=m["name"].strip(),
                          at_evals=int(m["evals"].replace("_", "").replace(",", "")))
    return TargetSpec(text=text, reference=text)


@dataclasses.dataclass(frozen=True)
class Target:
    """A target resolved in one domain.

    Attributes:
        spec: The parsed item.
        domain: The domain.
        value: The target QD-score (nan: undefined in this domain, see ``definition``).
        definition: What the value is, in words (with the runs it averages).
    """

    spec: TargetSpec
    domain: str
    value: float
    definition: str

    @property
    def defined(self) -> bool:
        return math.isfinite(self.value)


def reference_group(name: str, groups: Sequence[Group]) -> Group | None:
    """The group of ``groups`` (one domain) named by a target: exact label, else the only
    group of that algorithm; None when there is none.

    Raises:
        ValueError: When the algorithm has several groups (labels with budgets or
            ``group_by`` params): the message lists the labels to choose from.
    """
    exact = [g for g in groups if g.label == name]
    if exact:
        return exact[0]
    same_algo = [g for g in groups if g.algo == name]
    if len(same_algo) > 1:
        labels = ", ".join(repr(g.label) for g in same_algo)
        raise ValueError(f"target={name}: {len(same_algo)} groups of {name} in "
                         f"{same_algo[0].domain} ({labels}); name one label")
    return same_algo[0] if same_algo else None


def value_at(*, evals: np.ndarray, qd: np.ndarray, at: float) -> float:
    """QD-score at the last logged point with at most ``at`` evaluations (nan: none).

    Args:
        evals: ``(k,)`` evaluations of the logged points, in logging order.
        qd: ``(k,)`` QD-scores there.
        at: Evaluations.
    """
    evals, qd = np.asarray(evals, dtype=np.float64), np.asarray(qd, dtype=np.float64)
    ok = np.flatnonzero(np.isfinite(evals) & np.isfinite(qd) & (evals <= at))
    return float(qd[ok[-1]]) if ok.size else math.nan


def _budget_at_least(run: RunRecord, hist: RunHistory, evals: int) -> bool:
    budget = run.budget
    if budget is None:
        return bool(hist.evals.size) and float(np.nanmax(hist.evals)) >= evals
    return budget >= evals


def resolve_target(spec: TargetSpec, *, domain: str, groups: Sequence[Group],
                   histories: Mapping[str, RunHistory] | None = None,
                   names: Names = BUILTIN_NAMES) -> Target:
    """The target's value in one domain.

    Args:
        spec: The parsed item.
        domain: The domain.
        groups: The domain's groups.
        histories: Run histories by run id (needed for ``group@evaluations``).
        names: The report's names of algorithms and domains (the definition's words).

    Raises:
        ValueError: As :func:`reference_group`; or ``@`` without histories.
    """
    if spec.value is not None:
        return Target(spec=spec, domain=domain, value=spec.value,
                      definition=f"fixed QD-score {spec.value:g}")
    group = reference_group(str(spec.reference), groups)
    if group is None:
        return Target(spec=spec, domain=domain, value=math.nan, definition=(
            f"undefined: no group {spec.reference!r} in {names.domain(domain)}"))
    name = names.label(group.label)
    if spec.at_evals is None:
        mean, _, n = mean_se(group.values(QD_KEY))
        return Target(spec=spec, domain=domain, value=mean,
                      definition=f"mean final QD-score of {name} (n={n} runs)")
    if histories is None:
        raise ValueError(f"target={spec.text}: needs the runs' metric histories")
    at = int(spec.at_evals)
    eligible = [r for r in group.runs if _budget_at_least(r, histories[r.run_id], at)]
    values = [value_at(evals=histories[r.run_id].evals, qd=histories[r.run_id].qd, at=at)
              for r in eligible]
    mean, _, n = mean_se(values)
    rule = (f"each run's value at its last logged point with ≤ {at:,} evaluations; "
            f"runs with a budget ≥ {at:,}")
    if n == 0:
        return Target(spec=spec, domain=domain, value=math.nan,
                      definition=f"undefined: no run of {name} with a budget ≥ {at:,}")
    return Target(spec=spec, domain=domain, value=mean,
                  definition=f"mean QD-score of {name} at {at:,} evaluations ({rule}, "
                             f"n={n} of {len(group.runs)})")


def resolve_targets(specs: Sequence[TargetSpec], *, groups: Sequence[Group],
                    histories: Mapping[str, RunHistory] | None = None,
                    names: Names = BUILTIN_NAMES) -> list[Target]:
    """Every target in every domain of ``groups`` (domain order, then ``specs`` order).

    Raises:
        ValueError: When a named target matches a group in no domain (a typo), or is
            ambiguous (:func:`reference_group`).
    """
    check_references(specs, groups=groups)
    domains = list(dict.fromkeys(g.domain for g in groups))
    return [resolve_target(spec, domain=d, groups=[g for g in groups if g.domain == d],
                           histories=histories, names=names) for d in domains for spec in specs]


def check_references(specs: Sequence[TargetSpec], *, groups: Sequence[Group]) -> None:
    """Fails early (before any history is fetched) on a name no domain knows.

    Raises:
        ValueError: As :func:`resolve_targets`.
    """
    domains = list(dict.fromkeys(g.domain for g in groups))
    for spec in specs:
        if spec.reference is None:
            continue
        if not any(reference_group(spec.reference, [g for g in groups if g.domain == d])
                   for d in domains):
            raise ValueError(f"target={spec.text}: no group {spec.reference!r} in any domain "
                             f"(groups: {sorted({g.label for g in groups})})")


# ---------------------------------------------------------------------------------- histories


@dataclasses.dataclass(frozen=True)
class RunHistory:
    """One run's logged points, in step order.

    Attributes:
        run_id: The run.
        evals: ``(k,)`` real evaluations (``evals/total``; the step where it is not logged).
        qd: ``(k,)`` final-archive QD-scores (``archive/qd_score``).
        seconds: ``(k,)`` the run's clock (``time/total_s``; 0 at an unlogged step with 0
            evaluations, nan at any other unlogged step).
        eval_seconds: ``(k,)`` the part of ``seconds`` spent in real evaluations (the running
            sum of ``time/eval_s``; same fill rule), or None when the run logged none.
    """

    run_id: str
    evals: np.ndarray
    qd: np.ndarray
    seconds: np.ndarray
    eval_seconds: np.ndarray | None = None


def history_from_metrics(*, run_id: str, qd: Mapping[int, float], evals: Mapping[int, float],
                         seconds: Mapping[int, float],
                         eval_seconds: Mapping[int, float] | None = None) -> RunHistory:
    """Aligns the ``{step: value}`` histories on the steps of ``qd`` (see :class:`RunHistory`).

    A run with no ``evals/total`` history uses the step as its evaluation count (as
    :func:`sasgen.report.curves.collect_curves` does). ``eval_seconds`` holds each outer
    iteration's ``time/eval_s``; the history keeps their running sum.
    """
    steps = sorted(qd)
    ev = np.array([float(evals[s]) if s in evals else (float(s) if not evals else math.nan)
                   for s in steps], dtype=np.float64)

    def aligned(values: Mapping[int, float]) -> np.ndarray:
        return np.array([float(values[s]) if s in values else (0.0 if ev[i] == 0 else math.nan)
                         for i, s in enumerate(steps)], dtype=np.float64)

    spent = None
    if eval_seconds:
        keys = sorted(eval_seconds)
        running = dict(zip(keys, np.cumsum([float(eval_seconds[k]) for k in keys])))
        spent = aligned(running)
    return RunHistory(run_id=run_id, evals=ev, qd=np.array([float(qd[s]) for s in steps]),
                      seconds=aligned(seconds), eval_seconds=spent)


def collect_histories(client, groups: Sequence[Group]) -> dict[str, RunHistory]:
    """:class:`RunHistory` of every run of ``groups``, by run id (three metric histories each)."""
    out = {}
    for g in groups:
        for r in g.runs:
            seconds = metric_history(client, r.run_id, TIME_KEY)
            if not seconds:
                log.warning("run %s has no %s history: no seconds to target", r.run_id, TIME_KEY)
            out[r.run_id] = history_from_metrics(
                run_id=r.run_id, qd=metric_history(client, r.run_id, QD_KEY),
                evals=metric_history(client, r.run_id, EVALS_KEY), seconds=seconds,
                eval_seconds=metric_history(client, r.run_id, EVAL_TIME_KEY))
    return out

# ---------------------------------------------------------------------------------- crossings


def first_crossing(*, evals: np.ndarray, qd: np.ndarray, seconds: np.ndarray,
                   target: float) -> tuple[float, float]:
    """Evaluations and seconds at the first logged point whose QD-score is ≥ ``target``.

    Args:
        evals: ``(k,)`` evaluations of the logged points, in logging order.
        qd: ``(k,)`` QD-scores.
        seconds: ``(k,)`` run clock (nan where not logged).
        target: The target QD-score.

    Returns:
        ``(evaluations, seconds)``; ``(nan, nan)`` when no point reaches the target (or the
        target is nan). No interpolation between logged points.
    """
    i = crossing_index(qd, target)
    if i is None:
        return math.nan, math.nan
    return float(np.asarray(evals, dtype=np.float64)[i]), \
        float(np.asarray(seconds, dtype=np.float64)[i])


def crossing_index(qd: np.ndarray, target: float) -> int | None:
    """Index of the first logged point whose QD-score is ≥ ``target`` (None: none, or nan)."""
    qd = np.asarray(qd, dtype=np.float64)
    if not math.isfinite(target):
        return None
    hit = np.flatnonzero(np.isfinite(qd) & (qd >= target))
    return int(hit[0]) if hit.size else None


def crossings_frame(targets: Sequence[Target], *, groups: Sequence[Group],
                    histories: Mapping[str, RunHistory]) -> pd.DataFrame:
    """One row per (target, run): ``reached``, ``evals``, ``seconds``, ``eval_seconds`` (the
    part of ``seconds`` spent in real evaluations; nan where not logged) and the run's machine
    tags (empty where the run carries none)."""
    rows = []
    for t in targets:
        for g in (g for g in groups if g.domain == t.domain):
            for r in g.runs:
                h = histories[r.run_id]
                i = crossing_index(h.qd, t.value)
                ev, sec = ((math.nan, math.nan) if i is None
                           else (float(h.evals[i]), float(h.seconds[i])))
                spent = (float(h.eval_seconds[i]) if i is not None and h.eval_seconds is not None
                         else math.nan)
                rows.append({
                    "domain": t.domain, "target": t.spec.text, "target_value": t.value,
                    "label": g.label, "algo": g.algo, "seed": r.seed, "run_id": r.run_id,
                    "reached": bool(math.isfinite(ev)), "evals": ev, "seconds": sec,
                    "eval_seconds": spent,
                    "final_qd": r.final(QD_KEY), "host": r.tags.get("sasgen.host", ""),
                    "threads": r.tags.get("threads", ""),
                    "cpu_model": r.tags.get(CPU_MODEL_TAG, ""),
                    "cpu_count": r.tags.get(CPU_COUNT_TAG, ""),
                })
    cols = ["domain", "target", "target_value", "label", "algo", "seed", "run_id", "reached",
            "evals", "seconds", "eval_seconds", "final_qd", "host", "threads", "cpu_model", "cpu_count"]
    return pd.DataFrame(rows, columns=cols)


_TABLE_COLS = ["domain", "target", "target_value", "target_definition", "label", "algo",
               "budget", "n_reached", "n_total", "evals_mean", "evals_se", "seconds_mean",
               "seconds_se", "seconds_n", "eval_cost_s", "other_seconds_mean", "break_even_s",
               "break_even"]


def break_even(*, evals: float, other: float, ref_evals: float, ref_other: float
               ) -> tuple[float, str]:
    """The cost of one real evaluation at which a group reaches the target as soon as the
    reference group does.

    With ``e`` evaluations and ``o`` seconds outside the real evaluations (surrogate training,
    inner loop, emitters) to target, a group's time to target at ``c`` seconds per evaluation is
    ``o + e c`` (``o`` does not depend on the simulator). The group is sooner than the reference
    when ``(e_ref - e) c > o - o_ref``.

    Returns:
        ``(c*, kind)``: kind ``above`` (sooner when an evaluation costs more than c*),
        ``below`` (sooner when it costs less than c*), ``always`` or ``never`` (c* nan), or
        ``""`` with nan inputs.
    """
    if not all(math.isfinite(v) for v in (evals, other, ref_evals, ref_other)):
        return math.nan, ""
    gap, extra = ref_evals - evals, other - ref_other
    if gap == 0:
        return math.nan, "always" if extra < 0 else "never"
    c = extra / gap
    if gap > 0:
        return (c, "above") if c > 0 else (math.nan, "always")
    return (c, "below") if c > 0 else (math.nan, "never")


def time_to_target_table(targets: Sequence[Target], *, groups: Sequence[Group],
                         histories: Mapping[str, RunHistory],
                         crossings: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (domain, target, group): n reached / n total and mean ± SE of the
    evaluations and seconds to target over the runs that reached it (``seconds_n``: those of
    them with a logged time). Means are nan where no run reached it.

    Where the target names a reference group (``cma_mae``, ``cma_mae@3000``), each other group
    also gets its break-even evaluation cost against it (:func:`break_even` on the group means
    of the evaluations and of the seconds outside real evaluations): the simulator speed at
    which the two would reach the target at the same time. ``eval_cost_s`` is the measured
    seconds per real evaluation of the group's runs up to the target.

    ``crossings``: :func:`crossings_frame` of the same targets, groups and histories, where the
    caller has it already (the report writes it too); computed here otherwise."""
    runs = (crossings if crossings is not None
            else crossings_frame(targets, groups=groups, histories=histories))
    rows = []
    for t in targets:
        ref = (reference_group(str(t.spec.reference), [g for g in groups if g.domain == t.domain])
               if t.spec.value is None else None)
        for g in (g for g in groups if g.domain == t.domain):
            mine = runs[(runs["domain"] == t.domain) & (runs["target"] == t.spec.text)
                        & (runs["label"] == g.label)]
            reached = mine[mine["reached"]]
            ev_m, ev_se, _ = mean_se(reached["evals"].to_numpy())
            s_m, s_se, s_n = mean_se(reached["seconds"].to_numpy())
            timed = reached[np.isfinite(reached["eval_seconds"].to_numpy(dtype=np.float64))
                            & np.isfinite(reached["seconds"].to_numpy(dtype=np.float64))]
            cost = (float(timed["eval_seconds"].sum() / timed["evals"].sum())
                    if len(timed) and timed["evals"].sum() > 0 else math.nan)
            other = (float((timed["seconds"] - timed["eval_seconds"]).mean())
                     if len(timed) else math.nan)
            timed_evals = float(timed["evals"].mean()) if len(timed) else math.nan
            rows.append({
                "domain": t.domain, "target": t.spec.text, "target_value": t.value,
                "target_definition": t.definition, "label": g.label, "algo": g.algo,
                "budget": budget_text(g), "n_reached": len(reached), "n_total": len(g.runs),
                "evals_mean": ev_m, "evals_se": ev_se, "seconds_mean": s_m, "seconds_se": s_se,
                "seconds_n": s_n, "eval_cost_s": cost, "other_seconds_mean": other,
                "break_even_s": math.nan,
                "break_even": "" if ref is None else ("reference" if g is ref else ""),
                "timed_evals": timed_evals,  # the break-even's e: the same runs as its o
            })
        if ref is not None:
            base = next(r for r in rows if r["domain"] == t.domain
                        and r["target"] == t.spec.text and r["label"] == ref.label)
            for r in rows:
                if r["domain"] == t.domain and r["target"] == t.spec.text and r is not base:
                    r["break_even_s"], r["break_even"] = break_even(
                        evals=r["timed_evals"], other=r["other_seconds_mean"],
                        ref_evals=base["timed_evals"], ref_other=base["other_seconds_mean"])
    return pd.DataFrame(rows, columns=_TABLE_COLS)


# ---------------------------------------------------------------------------------- machine


def machine_note(runs: Sequence[RunRecord]) -> str:
    """The machine behind the times, from the runs' tags; says so when they do not record it.

    Reads :data:`CPU_MODEL_TAG` and :data:`CPU_COUNT_TAG` (CPU model and core count) and, as
    context, ``sasgen.host`` and ``threads`` (the job's thread pool, ``sasgen.threads``).
    """
    def counts(key: str) -> str:
        values = [r.tags.get(key) for r in runs if r.tags.get(key)]
        return ", ".join(f"`{v}` ({values.count(v)} runs)" for v in dict.fromkeys(values))

    model, cores = counts(CPU_MODEL_TAG), counts(CPU_COUNT_TAG)
    if model or cores:
        text = (f"Machine: CPU {model or 'not recorded'}; cores {cores or 'not recorded'} "
                f"(run tags `{CPU_MODEL_TAG}`, `{CPU_COUNT_TAG}`).")
    else:
        text = (f"Machine: **not recorded.** The runs carry no CPU model or core count (no "
                f"`{CPU_MODEL_TAG}` / `{CPU_COUNT_TAG}` tags), so these seconds cannot be tied "
                "to a CPU; compare them only between runs of one machine.")
    hosts, threads = counts("sasgen.host"), counts("threads")
    extra = [f"hosts {hosts}" if hosts else "", f"threads {threads}" if threads else ""]
    extra = [e for e in extra if e]
    return text + (f" The runs record {'; '.join(extra)}." if extra else "")


# ---------------------------------------------------------------------------------- markdown


def _fmt(mean: float, se: float, digits: int) -> str:
    if not math.isfinite(mean):
        return "–"
    text = f"{mean:,.{digits}f}"
    return f"{text} ± {se:,.{digits}f}" if math.isfinite(se) else text


def _cells(r: pd.Series) -> list[str]:
    if int(r["n_reached"]) == 0:
        return ["not reached", "not reached"]
    seconds = _fmt(float(r["seconds_mean"]), float(r["seconds_se"]), 1)
    if int(r["seconds_n"]) < int(r["n_reached"]):
        seconds = (f"{seconds} (n={int(r['seconds_n'])}, no time logged by the others)"
                   if int(r["seconds_n"]) else "no time logged")
    return [_fmt(float(r["evals_mean"]), float(r["evals_se"]), 0), seconds]


def _break_even_cell(r: pd.Series) -> str:
    kind, c = r["break_even"], float(r["break_even_s"])
    return {"reference": "(reference)", "always": "always", "never": "never",
            "above": f"> {c:.3g} s", "below": f"< {c:.3g} s"}.get(kind, "–")


def time_to_target_markdown(df: pd.DataFrame, *, experiment: str, machine: str,
                            notes: Sequence[str] = (), names: Names = BUILTIN_NAMES) -> str:
    """Markdown of :func:`time_to_target_table`: one table per domain and target.

    Args:
        df: The table.
        experiment: Title.
        machine: :func:`machine_note` of the runs (the footnote).
        notes: Extra lines (e.g. targets undefined in a domain).
        names: The report's names of algorithms and domains.
    """
    parts = [
        f"# Time to target ({experiment})\n",
        "Real evaluations and wall time (`time/total_s`, seconds of the run's own clock) at "
        "which the final-archive QD-score (`archive/qd_score`) first reaches the target: the "
        "first logged outer iteration whose QD-score is ≥ the target, no interpolation. "
        "Mean ± standard error over the runs that reached it; *reached* gives n reached / n "
        "total, and a run that never reached it is not reached (never imputed). Means over "
        "the runs that reached a target only: read them together with n reached.\n",
        *[f"> **Note:** {n}\n" for n in notes],
    ]
    for (domain, target), sub in df.groupby(["domain", "target"], sort=False):
        first = sub.iloc[0]
        value = float(first["target_value"])
        parts.append(f"## {names.domain(domain)}: target `{target}`\n")
        if not math.isfinite(value):
            parts.append(f"Target {first['target_definition']}.\n")
            continue
        parts.append(f"Target QD-score **{value:,.2f}**: {first['target_definition']}.\n")
        rows = [[names.label(r["label"]), r["budget"],
                 f"{int(r['n_reached'])} / {int(r['n_total'])}", *_cells(r)]
                for _, r in sub.iterrows()]
        headers = ["Algorithm", "budget", "reached", "evaluations to target", "seconds to target"]
        ref = sub[sub["break_even"] == "reference"]
        if len(ref):
            name = names.label(ref.iloc[0]["label"])
            headers += ["s per real evaluation", f"sooner than {name} when an evaluation takes"]
            for row, (_, r) in zip(rows, sub.iterrows()):
                cost = float(r["eval_cost_s"])
                row += [f"{cost:.4f}" if math.isfinite(cost) else "–", _break_even_cell(r)]
        parts.append(markdown_table(headers, rows))
    parts.append(
        "---\n\nSeconds are `time/total_s`: the sum of the outer-iteration times (`time/itr_s`) "
        "without checkpoint writes and MLflow logging, 0 s before the first iteration. "
        "Where a target names a reference group, *s per real evaluation* is the measured "
        "`time/eval_s` per evaluation up to the target, and the last column the cost of one "
        "real evaluation at which a group would reach the target as soon as the reference: "
        "its seconds outside real evaluations (surrogate training, inner loop, emitters) do "
        "not depend on the simulator, so with e evaluations and o other seconds its time is "
        "o + e·c at c seconds per evaluation. "
        f"{machine} Each run's crossing is in `time_to_target_runs.csv`.\n")
    return "\n".join(parts)


# ---------------------------------------------------------------------------------- figure


def time_curves(histories: Mapping[str, RunHistory], *, groups: Sequence[Group],
                grid_points: int = 200) -> list[GroupCurve]:
    """QD-score against the run clock on a per-domain grid of seconds (0 to the longest run),
    mean ± SE per group, as :func:`sasgen.report.curves.collect_curves` does for evaluations
    (linear interpolation between logged points, no extrapolation)."""
    series = {}
    for g in groups:
        for r in g.runs:
            h = histories[r.run_id]
            ok = np.isfinite(h.seconds)
            series[r.run_id] = (h.seconds[ok], h.qd[ok])
    return curves_on_grid(groups, series, grid_points=grid_points)


def time_curves_frame(curves: Sequence[GroupCurve]) -> pd.DataFrame:
    """Long table ``domain, label, seconds, mean, se, n`` of :func:`time_curves` (the CSV)."""
    return curves_frame(curves, x="seconds")


_TARGET_STYLES = ("--", ":", "-.", (0, (5, 1, 1, 1)))


def _draw_targets(ax, targets: Sequence[Target]) -> None:
    for k, t in enumerate(x for x in targets if x.defined):
        ax.axhline(t.value, color="0.25", lw=1.1, ls=_TARGET_STYLES[k % len(_TARGET_STYLES)],
                   label=f"target {t.spec.text} = {t.value:,.1f}")


def plot_time_curves(path: str | os.PathLike, *, eval_curves: Sequence[GroupCurve],
                     wall_curves: Sequence[GroupCurve], targets: Sequence[Target],
                     ylabel: str = "QD-score", title: str = "",
                     names: Names = BUILTIN_NAMES) -> Path:
    """One row per domain: QD-score against evaluations (left) and against wall time (right),
    mean ± SE band per group as in :func:`sasgen.report.curves.plot_curves`, targets as
    horizontal lines in both panels."""
    domains = list(dict.fromkeys(c.domain for c in [*eval_curves, *wall_curves])) or [""]
    colors = curve_colors([*eval_curves, *wall_curves])
    fig = new_figure(figsize=(9.6, 3.7 * len(domains)))
    axes = fig.subplots(len(domains), 2, squeeze=False)
    for row, domain in zip(axes, domains):
        mine = [t for t in targets if t.domain == domain]
        for ax, curves, xlabel in ((row[0], eval_curves, "evaluations"),
                                   (row[1], wall_curves, "wall time (s, time/total_s)")):
            _draw_targets(ax, mine)
            draw_curves(ax, [c for c in curves if c.domain == domain], colors, xlabel=xlabel,
                        ylabel=ylabel, title=f"{names.domain(domain)}, vs {xlabel.split(' (')[0]}",
                        names=names)
    if title:
        fig.suptitle("\n".join(textwrap.wrap(title, 100)), fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)
