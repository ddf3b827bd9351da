"""Report tables: QD-score (paper Table 2/3), significance tests, logged surrogate errors.

Each builder returns a long-format ``pandas.DataFrame`` (one row per group or pair; written as
CSV) and :func:`markdown_table` renders the Markdown versions.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from sasgen.report.runs import BUILTIN_NAMES, Group, Names
from sasgen.report.stats import holm, mean_se, welch

__all__ = [
    "count",
    "SURROGATE_METRICS",
    "budget_text",
    "comparable",
    "fmt_finite",
    "fmt_mean_se",
    "incomparable_pairs",
    "logged_surrogate_table",
    "markdown_table",
    "qd_markdown",
    "qd_table",
    "significance_markdown",
    "significance_table",
    "surrogate_columns",
    "surrogate_markdown",
]

#: Final-archive metrics of the QD table: (metric key, column prefix).
_QD_METRICS = (
    ("archive/qd_score", "qd"),
    ("archive/coverage", "coverage"),
    ("archive/obj_max", "obj_max"),
    ("archive/num_elites", "num_elites"),
    ("evals/total", "evals"),
)


def budget_text(group: Group) -> str:
    """A group's budget for the tables: ``300``, or ``300, 600 (pooled)`` when budgets were
    pooled on request, ``?`` when unknown."""
    budgets = group.budgets
    text = ", ".join("?" if b is None else str(b) for b in budgets)
    return f"{text} (pooled)" if len(budgets) > 1 else text


def count(n: int, noun: str) -> str:
    """``1 run``, ``2 runs``: a count with its noun in the right number."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def fmt_finite(value: float, spec: str = ".2f") -> str:
    """``value`` formatted with ``spec``; ``"–"`` where it is nan or infinite (no test)."""
    return format(value, spec) if math.isfinite(value) else "–"


def fmt_mean_se(mean: float, se: float, digits: int = 2) -> str:
    """``"12.34 ± 0.56"``; ``"12.34"`` without a standard error, ``"–"`` without a mean."""
    if not math.isfinite(mean):
        return "–"
    if not math.isfinite(se):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {se:.{digits}f}"


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table (``|`` in cells is escaped)."""
    def cell(v: object) -> str:
        return str(v).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(cell(h) for h in headers) + " |",
             "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------- QD-score


def _normalized(group: Group) -> np.ndarray:
    out = []
    for r in group.runs:
        lo, hi = r.objective_range
        out.append(r.final("archive/qd_score") / (r.cells * (hi - lo)))
    return np.array(out)


def qd_table(groups: Sequence[Group]) -> pd.DataFrame:
    """Final QD-score, normalized QD-score, coverage and best objective per group.

    Normalized QD-score = QD / (cells · (max_obj − min_obj)) with the cells and the objective
    range of each run's config (paper Sec. 5). Mean ± standard error over seeds.
    """
    rows = []
    for g in groups:
        first = g.runs[0]
        lo, hi = first.objective_range
        row: dict[str, object] = {
            "domain": g.domain, "algo": g.algo, "label": g.label, "n": len(g.runs),
            "seeds": " ".join(str(s) for s in g.seeds), "budget": budget_text(g),
        }
        for key, prefix in _QD_METRICS:
            m, se, _ = mean_se(g.values(key))
            row[f"{prefix}_mean"], row[f"{prefix}_se"] = m, se
        m, se, _ = mean_se(_normalized(g))
        row["norm_qd_mean"], row["norm_qd_se"] = m, se
        row.update(cells=first.cells, obj_min=lo, obj_max=hi,
                   run_ids=" ".join(r.run_id for r in g.runs))
        rows.append(row)
    cols = ["domain", "algo", "label", "n", "seeds", "budget", "qd_mean", "qd_se", "norm_qd_mean",
            "norm_qd_se", "coverage_mean", "coverage_se", "obj_max_mean", "obj_max_se",
            "num_elites_mean", "num_elites_se", "evals_mean", "evals_se", "cells", "obj_min",
            "obj_max", "run_ids"]
    return pd.DataFrame(rows, columns=cols)


def _pivot(df: pd.DataFrame, mean: str, se: str, digits: int, with_n: bool,
           names: Names) -> str:
    domains = list(dict.fromkeys(df["domain"]))
    labels = list(dict.fromkeys(df["label"]))
    rows = []
    for label in labels:
        row: list[object] = [names.label(label)]
        for d in domains:
            hit = df[(df["label"] == label) & (df["domain"] == d)]
            if hit.empty:
                row.append("–")
                continue
            h = hit.iloc[0]
            text = fmt_mean_se(float(h[mean]), float(h[se]), digits)
            row.append(f"{text} (n={int(h['n'])})" if with_n else text)
        rows.append(row)
    return markdown_table(["Algorithm"] + [names.domain(d) for d in domains], rows)


def qd_markdown(df: pd.DataFrame, *, experiment: str, warnings: Sequence[str] = (),
                names: Names = BUILTIN_NAMES) -> str:
    """Markdown of :func:`qd_table`: the Table 2-style pivot, the normalized pivot, all columns.

    Args:
        df: The QD table.
        experiment: Title.
        warnings: Lines shown as warnings above the tables (e.g. mixed budgets).
        names: The report's names of algorithms and domains (:meth:`Names.of` its runs).
    """
    parts = [
        f"# QD-score at the end of the runs ({experiment})\n",
        *[f"> **Warning:** {w}\n" for w in warnings],
        "Mean ± standard error over seeds (n = runs). QD-score = sum of the objectives of the "
        "final-archive elites (offset 0). Normalized QD-score = QD / (cells · (max_obj − "
        "min_obj)), cells and objective range from each run's config.\n",
        "## QD-score (paper Table 2 / 3)\n",
        _pivot(df, "qd_mean", "qd_se", 2, True, names),
        "\n## Normalized QD-score\n",
        _pivot(df, "norm_qd_mean", "norm_qd_se", 4, False, names),
        "\n## All final metrics\n",
    ]
    rows = []
    for _, r in df.iterrows():
        rows.append([
            names.domain(r["domain"]), names.label(r["label"]), int(r["n"]), r["seeds"],
            r["budget"],
            fmt_mean_se(r["qd_mean"], r["qd_se"], 2),
            fmt_mean_se(r["norm_qd_mean"], r["norm_qd_se"], 4),
            fmt_mean_se(r["coverage_mean"], r["coverage_se"], 4),
            fmt_mean_se(r["obj_max_mean"], r["obj_max_se"], 2),
            f"{r['evals_mean']:.0f}" if math.isfinite(r["evals_mean"]) else "–",
            int(r["cells"]), f"[{r['obj_min']:g}, {r['obj_max']:g}]",
        ])
    parts.append(markdown_table(
        ["Domain", "Algorithm", "n", "seeds", "budget", "QD-score", "normalized QD-score",
         "coverage",
         "best objective", "evaluations", "cells", "objective range"], rows))
    return "\n".join(parts)


# ---------------------------------------------------------------------------------- tests


def significance_table(groups: Sequence[Group], *, alpha: float = 0.05,
                       metric: str = "archive/qd_score") -> pd.DataFrame:
    """Welch t-tests of the final QD-scores between every pair of groups of each domain.

    Only groups of one and the same budget are compared (:func:`comparable`); the other pairs
    are listed by :func:`incomparable_pairs`. ``t > 0`` means group A has the higher mean.
    ``p_holm`` is Holm-Bonferroni adjusted within each domain; ``significant`` compares it with
    ``alpha``.
    """
    rows = []
    for domain in dict.fromkeys(g.domain for g in groups):
        in_domain = [g for g in groups if g.domain == domain]
        block = []
        for a, b in itertools.combinations(in_domain, 2):
            if not comparable(a, b):
                continue
            va, vb = a.values(metric), b.values(metric)
            t, p = welch(va, vb)
            ma, _, na = mean_se(va)
            mb, _, nb = mean_se(vb)
            block.append({"domain": domain, "a": a.label, "b": b.label, "n_a": na, "n_b": nb,
                          "mean_a": ma, "mean_b": mb, "diff": ma - mb, "t": t, "p": p})
        for row, ph in zip(block, holm([r["p"] for r in block])):
            row["p_holm"] = ph
            row["significant"] = bool(math.isfinite(ph) and ph < alpha)
        rows.extend(block)
    cols = ["domain", "a", "b", "n_a", "n_b", "mean_a", "mean_b", "diff", "t", "p", "p_holm",
            "significant"]
    return pd.DataFrame(rows, columns=cols)


def comparable(a: Group, b: Group) -> bool:
    """Whether two groups' final values may be tested against each other: same domain and one
    shared, known budget."""
    return (a.domain == b.domain and len(a.budgets) == 1 and a.budgets == b.budgets
            and a.budgets[0] is not None)


def incomparable_pairs(groups: Sequence[Group]) -> list[tuple[str, str, str]]:
    """``(domain, label A, label B)`` of the pairs :func:`significance_table` leaves out."""
    out = []
    for domain in dict.fromkeys(g.domain for g in groups):
        in_domain = [g for g in groups if g.domain == domain]
        out += [(domain, a.label, b.label) for a, b in itertools.combinations(in_domain, 2)
                if not comparable(a, b)]
    return out


def _fmt_p(p: float) -> str:
    if not math.isfinite(p):
        return "–"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def significance_markdown(df: pd.DataFrame, *, experiment: str, alpha: float,
                          skipped: Sequence[tuple[str, str, str]] = (),
                          names: Names = BUILTIN_NAMES) -> str:
    """Markdown of :func:`significance_table`, one table per domain.

    Args:
        df: The test table.
        experiment: Title.
        alpha: Significance level.
        skipped: Pairs left out because their budgets differ (:func:`incomparable_pairs`).
        names: The report's names of algorithms and domains.
    """
    parts = [f"# Pairwise Welch t-tests on the final QD-score ({experiment})\n",
             "scipy.stats.ttest_ind(equal_var=False); t > 0: A has the higher mean. p (Holm): "
             f"Holm-Bonferroni within the domain; * marks p (Holm) < {alpha:g}. Fewer than two "
             "runs in a group: –. Only groups of the same budget are compared.\n"]
    for domain in dict.fromkeys(df["domain"]):
        sub = df[df["domain"] == domain]
        rows = [[names.label(r["a"]), names.label(r["b"]), f"{int(r['n_a'])} / {int(r['n_b'])}",
                 f"{r['diff']:.2f}" if math.isfinite(r["diff"]) else "–",
                 fmt_finite(r["t"]),
                 _fmt_p(r["p"]), _fmt_p(r["p_holm"]), "*" if r["significant"] else ""]
                for _, r in sub.iterrows()]
        parts += [f"## {names.domain(domain)}\n",
                  markdown_table(["A", "B", "n (A / B)", "mean A − mean B", "t", "p",
                                  "p (Holm)", ""], rows)]
    if df.empty:
        parts.append("(no domain has two groups of the same budget to compare)\n")
    if skipped:
        parts.append("## Not compared (different or pooled budgets)\n")
        parts.append("".join(f"- {names.domain(d)}: {names.label(a)} vs {names.label(b)}\n"
                             for d, a, b in skipped))
    return "\n".join(parts)


# ---------------------------------------------------------------------------------- surrogate

#: Per-run surrogate error metrics logged by SAS / DSAS every outer iteration.
SURROGATE_METRICS = ("surrogate/mae_objective", "surrogate/cell_hit", "surrogate/cell_manhattan")


def _measure_names(group: Group, names: Mapping[str, Sequence[str]]) -> list[str]:
    if group.domain in names:
        return list(names[group.domain])
    keys = {k for r in group.runs for k in r.metrics if k.startswith("surrogate/mae_")}
    return sorted(k.removeprefix("surrogate/mae_") for k in keys - {"surrogate/mae_objective"})


def logged_surrogate_table(
    groups: Sequence[Group], *, measure_names: Mapping[str, Sequence[str]] | None = None
) -> pd.DataFrame:
    """Final logged ``surrogate/...`` errors of the surrogate runs, mean ± SE over seeds.

    These are the errors of each run's surrogate on the batch it chose last (measured before
    that batch was added to its dataset); the paper's cross-run procedure is
    :mod:`sasgen.report.surrogate_table`.

    Args:
        groups: All groups; those without ``surrogate/mae_objective`` are skipped.
        measure_names: Measure names per domain (default: from the metric keys).
    """
    rows = []
    for g in groups:
        if not any("surrogate/mae_objective" in r.metrics for r in g.runs):
            continue
        runs = [r for r in g.runs if "surrogate/mae_objective" in r.metrics]
        sub = Group(domain=g.domain, label=g.label, algo=g.algo, runs=runs, budget=g.budget)
        row: dict[str, object] = {"domain": g.domain, "algo": g.algo, "label": g.label,
                                  "n": len(runs)}
        m, se, _ = mean_se(sub.values("surrogate/mae_objective"))
        row["mae_objective_mean"], row["mae_objective_se"] = m, se
        for i, name in enumerate(_measure_names(g, measure_names or {}), start=1):
            m, se, _ = mean_se(sub.values(f"surrogate/mae_{name}"))
            row[f"measure_{i}"] = name
            row[f"mae_measure_{i}_mean"], row[f"mae_measure_{i}_se"] = m, se
        for key, col in (("surrogate/cell_hit", "cell_hit"),
                         ("surrogate/cell_manhattan", "manhattan")):
            m, se, _ = mean_se(sub.values(key))
            row[f"{col}_mean"], row[f"{col}_se"] = m, se
        rows.append(row)
    return pd.DataFrame(rows, columns=surrogate_columns(["domain", "algo", "label", "n"], rows))


def surrogate_columns(lead: Sequence[str], rows: Sequence[Mapping[str, object]]) -> list[str]:
    """The columns of a surrogate error table: ``lead``, the objective's MAE, one
    ``measure_<i>`` name and its MAE per measure (as many as the row of most measures has; the
    paper's two for a table without rows), then the cell hit and Manhattan distance."""
    count = max((sum(1 for k in r if str(k).startswith("measure_")) for r in rows), default=2)
    measures = [c for i in range(1, count + 1)
                for c in (f"measure_{i}", f"mae_measure_{i}_mean", f"mae_measure_{i}_se")]
    return [*lead, "mae_objective_mean", "mae_objective_se", *measures, "cell_hit_mean",
            "cell_hit_se", "manhattan_mean", "manhattan_se"]


def _measure_count(df: pd.DataFrame) -> int:
    """The ``measure_<i>`` columns of a surrogate error table."""
    return sum(1 for c in df.columns if re.fullmatch(r"measure_\d+", str(c)))


def surrogate_markdown(df: pd.DataFrame, *, title: str, note: str, names: Names = BUILTIN_NAMES,
                       objective_units: Mapping[str, str] | None = None) -> str:
    """Markdown of a surrogate error table (logged or cross-run): Table 1 columns + cells.

    Args:
        df: The table.
        title: Its title.
        note: The paragraph under the title.
        names: The report's names of algorithms and domains.
        objective_units: The unit of each domain's objective (``Objective.unit``, as the runs
            logged it: :attr:`~sasgen.report.domain_info.DomainInfo.objective_unit`). A unit
            that every row's domain shares is the objective column's
            (``objective MAE (s)``); domains of different units give each cell its own; no
            unit, no unit.
    """
    def ms(r: pd.Series, prefix: str, digits: int = 4) -> str:
        return fmt_mean_se(float(r[f"{prefix}_mean"]), float(r[f"{prefix}_se"]), digits)

    units = {d: str((objective_units or {}).get(d) or "") for d in dict.fromkeys(df["domain"])}
    shared = set(units.values())
    header_unit = next(iter(shared)) if len(shared) == 1 else ""

    def objective_cell(r: pd.Series) -> str:
        text, unit = ms(r, "mae_objective", 3), units[r["domain"]]
        return f"{text} {unit}" if len(shared) > 1 and unit and text != "–" else text

    count = _measure_count(df)
    rows = []
    for _, r in df.iterrows():
        rows.append([
            names.domain(r["domain"]), names.label(r["label"]), int(r["n"]), objective_cell(r),
            *(f"{r[f'measure_{i}']}: {ms(r, f'mae_measure_{i}')}"
              if isinstance(r[f"measure_{i}"], str) else "–" for i in range(1, count + 1)),
            ms(r, "cell_hit", 3), ms(r, "manhattan", 2),
        ])
    objective = f"objective MAE ({header_unit})" if header_unit else "objective MAE"
    body = markdown_table(["Domain", "Algorithm", "n", objective,
                           *(f"measure {i} MAE" for i in range(1, count + 1)), "cell hit",
                           "Manhattan distance"], rows)
    if df.empty:
        body = "(no run with a surrogate)\n"
    return f"# {title}\n\n{note}\n\n{body}"
