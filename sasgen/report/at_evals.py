"""The archive metrics at equal real-evaluation budgets inside longer runs (``at_evals=``).

The paper compares algorithms at equal real-evaluation budgets (Sec. 5). A run's final metrics
give that comparison at its own budget only; ``python -m sasgen.report at_evals=[1000,2000]``
adds, for each N, the QD-score, coverage and normalized QD-score of every group at N
evaluations, with the pairwise Welch tests (Holm within each domain), from the logged metric
histories:

* each run's value at N is the one logged at its last outer iteration with at most N real
  evaluations (``evals/total``), no interpolation: an algorithm whose batch does not stop at N
  is read a little before it (the table says how many evaluations the values stand at);
* a run whose budget is below N, or that logged no point with evaluations ≤ N, is left out;
  a group with no such run is left out of that N's tables.

The groups at N are the report's groups with every run's final metrics replaced by its values
at N, so the tables are :func:`sasgen.report.tables.qd_table` and
:func:`~sasgen.report.tables.significance_table` themselves.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from sasgen.report.runs import Group, RunRecord
from sasgen.report.tables import _QD_METRICS, fmt_finite, markdown_table

__all__ = ["AT_METRICS", "at_evals_markdown", "collect_at_histories", "groups_at", "metrics_at"]

#: The metrics read at N evaluations (the keys of the final-metric tables).
AT_METRICS: tuple[str, ...] = tuple(key for key, _ in _QD_METRICS)


def metrics_at(histories: Mapping[str, Mapping[int, float]], evals: int) -> dict[str, float] | None:
    """The metrics at the last logged step with ``evals/total`` ≤ ``evals``.

    Args:
        histories: ``{metric: {step: value}}`` of one run (``evals/total`` among them).
        evals: The budget N.

    Returns:
        ``{metric: value}`` at that step (a metric not logged there is left out), or None when
        no step has at most N evaluations.
    """
    ev = histories.get("evals/total", {})
    steps = [s for s in sorted(ev) if ev[s] <= evals]
    if not steps:
        return None
    step = steps[-1]
    return {key: float(h[step]) for key, h in histories.items() if step in h}


def groups_at(groups: Sequence[Group], evals: int,
              histories: Mapping[str, Mapping[str, Mapping[int, float]]]) -> list[Group]:
    """The groups with every run's final metrics replaced by its metrics at ``evals``.

    Runs with a budget below ``evals`` or no logged point at or below it are dropped, and so
    are groups left empty. Every kept run (and group) stands at budget ``evals``, so groups of
    different budgets are compared at N (:func:`sasgen.report.tables.comparable`). ``histories`` maps run id → metric → ``{step: value}``.
    """
    out = []
    for g in groups:
        runs: list[RunRecord] = []
        for r in g.runs:
            budget = r.budget
            if budget is not None and budget < evals:
                continue
            values = metrics_at(histories.get(r.run_id, {}), evals)
            if values is None:
                continue
            # At N every run stands at budget N, so groups of longer runs compare at N.
            runs.append(dataclasses.replace(r, metrics={**r.metrics, **values},
                                            params={**r.params, "budget": str(evals)}))
        if runs:
            out.append(dataclasses.replace(g, runs=runs, budget=evals))
    return out


def collect_at_histories(client, groups: Sequence[Group]
                         ) -> dict[str, dict[str, dict[int, float]]]:
    """``{run_id: {metric: {step: value}}}`` of :data:`AT_METRICS` for every run of ``groups``."""
    out: dict[str, dict[str, dict[int, float]]] = {}
    for g in groups:
        for r in g.runs:
            out[r.run_id] = {key: {int(m.step): float(m.value)
                                   for m in client.get_metric_history(r.run_id, key)}
                             for key in AT_METRICS}
    return out


def at_evals_markdown(tables: Sequence[tuple[int, pd.DataFrame, pd.DataFrame]], *,
                      experiment: str, alpha: float) -> str:
    """One section per N: the metrics at N evaluations and the pairwise tests at N."""
    lines = [f"# Archive metrics at equal real evaluations ({experiment})", "",
             "Each run's values at its last logged outer iteration with at most N real "
             "evaluations (`evals/total`; no interpolation): *at evaluations* says where they "
             "stand. Mean ± standard error over seeds (n = runs); normalized QD-score = QD / "
             "(cells · (max_obj − min_obj)). Tests: Welch's t-test between every pair of "
             f"groups of a domain, Holm-adjusted within the domain, significant at {alpha:g}.",
             ""]
    for evals, qd, sig in tables:
        lines += [f"## At {evals:,} evaluations", ""]
        rows = []
        for _, r in qd.iterrows():
            rows.append([r["domain"], r["label"], int(r["n"]), r["seeds"],
                         _ms(r["evals_mean"], r["evals_se"], 0),
                         _ms(r["qd_mean"], r["qd_se"], 2),
                         _ms(r["coverage_mean"], r["coverage_se"], 4),
                         _ms(r["norm_qd_mean"], r["norm_qd_se"], 4)])
        lines += [markdown_table(["domain", "algorithm", "n", "seeds", "at evaluations",
                                  "QD-score", "coverage", "normalized QD-score"], rows), ""]
        if len(sig):
            # A group of one run has no test: its t, p and verdict read "–", not "nan"/"no".
            srows = [[r["domain"], r["a"], r["b"], f"{r['diff']:+.2f}",
                      fmt_finite(r["t"]),
                      _p(r["p"]), _p(r["p_holm"]),
                      ("yes" if r["significant"] else "no") if math.isfinite(r["p_holm"])
                      else "–"]
                     for _, r in sig.iterrows()]
            lines += [f"Pairwise tests of the QD-score at {evals:,} evaluations:", "",
                      markdown_table(["domain", "A", "B", "mean A − mean B", "t", "p",
                                      "p (Holm)", "significant"], srows), ""]
    return "\n".join(lines)


def _ms(mean: float, se: float, digits: int) -> str:
    if not math.isfinite(mean):
        return "–"
    if not math.isfinite(se):
        return f"{mean:,.{digits}f}"
    return f"{mean:,.{digits}f} ± {se:,.{digits}f}"


def _p(p: float) -> str:
    return "–" if not np.isfinite(p) else (f"{p:.2e}" if p < 1e-3 else f"{p:.4f}")
