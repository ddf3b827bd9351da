"""The experiment report: tables, curves, heatmaps and significance tests of an MLflow experiment.

:func:`build_report` reads the FINISHED job runs (no sweep parents, no report runs), groups them
by domain, algorithm and budget (runs of different budgets are never averaged together unless
``pool_budgets=true``, and either way a warning names them) and writes, to ``out`` and as
artifacts ``report/`` of a new ``report`` run in the (first) experiment:

=============================  ==================================================================
``qd_table.md`` / ``.csv``     final QD-score, normalized QD-score, coverage, best objective
                               (mean ± SE over seeds, n) — paper Table 2 / 3
``significance.md`` / ``.csv``  Welch t-tests of the final QD-scores between groups of one budget
``qd_curves.png`` / ``.csv``   QD-score vs evaluations, mean ± SE band per algorithm and domain
``heatmaps.png``               final archives, algorithms × domains (Fig. 8-9); also one
                               ``heatmaps_<domain>.png`` per domain
``heatmaps.html``              the same heatmaps, each linking to its run's scenario explorer
``surrogate_logged.md/.csv``   final logged ``surrogate/...`` errors of SAS / DSAS runs
``time_to_target.md/.csv``     with ``target=...``: evaluations and wall time to reach each
                               target QD-score per group (``time_to_target_runs.csv``: per run)
``qd_time_curves.png/.csv``    with ``target=...``: QD-score vs evaluations and vs wall time,
                               targets as horizontal lines (:mod:`~sasgen.report.time_to_target`)
``at_evals.md`` / ``.csv``     with ``at_evals=[N, ...]``: QD-score, coverage and normalized
                               QD-score at N evaluations inside longer runs, with the pairwise
                               tests at N (:mod:`~sasgen.report.at_evals`)
``README.md``                  index of the above with the run list
=============================  ==================================================================
"""

from __future__ import annotations

import dataclasses
import logging
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sasgen.report.at_evals import at_evals_markdown, collect_at_histories, groups_at
from sasgen.report.config import experiments_of
from sasgen.report.curves import collect_curves, curves_frame, plot_curves
from sasgen.report.domain_info import DomainInfo, domain_info
from sasgen.report.explore_links import write_heatmap_index
from sasgen.report.heatmaps import ArchivePanel, heatmap_run_of, plot_heatmap_grid
from sasgen.report.publish import log_report_run
from sasgen.report.runs import (
    Group,
    Names,
    client_for,
    download_artifact,
    fetch_runs,
    group_runs,
    mixed_budget_warnings,
)
from sasgen.report.tables import (
    budget_text,
    count,
    incomparable_pairs,
    logged_surrogate_table,
    markdown_table,
    qd_markdown,
    qd_table,
    significance_markdown,
    significance_table,
    surrogate_markdown,
)
from sasgen.report.time_to_target import (
    TargetSpec,
    check_references,
    collect_histories,
    crossings_frame,
    machine_note,
    parse_target,
    plot_time_curves,
    resolve_targets,
    time_curves,
    time_curves_frame,
    time_to_target_markdown,
    time_to_target_table,
)

__all__ = ["ReportOutcome", "build_report", "heatmap_panels"]

log = logging.getLogger("sasgen.report")


@dataclasses.dataclass
class ReportOutcome:
    """What :func:`build_report` produced.

    Attributes:
        out: Output folder.
        files: Files written there.
        run_id: The report run (None when not logged).
        groups: The run groups.
        qd: The QD table.
        significance: The t-test table.
        surrogate: The logged surrogate error table.
        warnings: Warnings of the report (runs of mixed budgets), also in ``README.md`` and
            ``qd_table.md``.
        time_to_target: The time-to-target table (None without ``target=``).
    """

    out: Path
    files: list[Path]
    run_id: str | None
    groups: list[Group]
    qd: pd.DataFrame
    significance: pd.DataFrame
    surrogate: pd.DataFrame
    warnings: list[str] = dataclasses.field(default_factory=list)
    time_to_target: pd.DataFrame | None = None


def heatmap_panels(client, groups: Sequence[Group], infos: dict[str, DomainInfo], *,
                   how: str = "first_seed") -> list[ArchivePanel]:
    """Downloads the final archive of each group's chosen run (any number of measures: 1 or 2
    draw as heatmaps, 3+ as grids of max-projections, :func:`plot_heatmap_grid`)."""
    panels = []
    with tempfile.TemporaryDirectory(prefix="sasgen-report-") as tmp:
        for k, g in enumerate(groups):
            run = heatmap_run_of(g, how)
            info = infos[g.domain]
            try:
                path = download_artifact(client, run.run_id, "archive/final_archive.parquet",
                                         Path(tmp) / str(k))
            except FileNotFoundError as exc:
                log.warning("no heatmap for %s/%s: %s", g.domain, g.label, exc)
                continue
            panels.append(ArchivePanel(
                domain=g.domain, label=g.label, archive=pd.read_parquet(path),
                dims=tuple(info.dims), ranges=tuple(info.ranges),
                objective_range=info.objective_range,
                measure_names=tuple(info.measure_labels or info.measure_names),
                objective_label=info.objective_label,
                caption=f"seed {run.seed}, QD {run.final('archive/qd_score'):.1f}, "
                        f"run {run.run_id[:8]}"))
    return panels


def _write_table(df: pd.DataFrame, md: str, out: Path, stem: str) -> list[Path]:
    csv, mdp = out / f"{stem}.csv", out / f"{stem}.md"
    df.to_csv(csv, index=False)
    mdp.write_text(md)
    return [mdp, csv]


def _index(experiment: str, groups: Sequence[Group], files: Sequence[Path], names: Names,
           warnings: Sequence[str] = (), extra: str = "") -> str:
    rows = [[names.domain(g.domain), names.label(g.label), budget_text(g), len(g.runs),
             " ".join(map(str, g.seeds)), " ".join(r.run_id[:8] for r in g.runs)]
            for g in groups]
    listing = "\n".join(f"- [{f.name}]({f.name})" for f in files)
    notes = "".join(f"> **Warning:** {w}\n\n" for w in warnings)
    return (f"# Report: {experiment}\n\n"
            f"{count(sum(len(g.runs) for g in groups), 'finished run')} in "
            f"{count(len(groups), 'group')}.\n\n"
            + notes
            + markdown_table(["Domain", "Algorithm", "budget", "n", "seeds", "runs"], rows)
            + (f"\n{extra}" if extra else "")
            + f"\n## Files\n\n{listing}\n")


def _target_summary(df: pd.DataFrame, machine: str, names: Names) -> str:
    """The README section of the time-to-target table: each target and who reached it."""
    lines = ["## Time to target", "",
             "Evaluations and wall time (`time/total_s`) until the final-archive QD-score first "
             "reaches each target: [time_to_target.md](time_to_target.md) (CSV: "
             "`time_to_target.csv`, per run `time_to_target_runs.csv`); QD-score vs evaluations "
             "and vs wall time: [qd_time_curves.png](qd_time_curves.png).", ""]
    for (domain, target), sub in df.groupby(["domain", "target"], sort=False):
        value = float(sub.iloc[0]["target_value"])
        head = f"- {names.domain(domain)}, `{target}`"
        if pd.isna(value):  # undefined in this domain
            lines.append(f"{head}: {sub.iloc[0]['target_definition']}")
            continue
        who = ", ".join(f"{names.label(r['label'])} {int(r['n_reached'])}/{int(r['n_total'])}"
                        for _, r in sub.iterrows())
        lines.append(f"{head} = {value:,.2f}: reached by {who}")
    return "\n".join(lines + ["", machine, ""])


def _time_to_target(client, groups: Sequence[Group], specs: Sequence[TargetSpec], *,
                    eval_curves, out: Path, title: str, grid_points: int, names: Names
                    ) -> tuple[list[Path], pd.DataFrame, str]:
    """Writes the time-to-target tables and the wall-time figure (``target=``): each run's
    crossings (``time_to_target_runs.csv``) once, and the group table from them."""
    histories = collect_histories(client, groups)
    targets = resolve_targets(specs, groups=groups, histories=histories, names=names)
    notes = [f"{names.domain(t.domain)}, target `{t.spec.text}`: {t.definition}."
             for t in targets if not t.defined]
    for n in notes:
        log.warning("%s", n)
    runs = [r for g in groups for r in g.runs]
    machine = machine_note(runs)
    crossings = crossings_frame(targets, groups=groups, histories=histories)
    df = time_to_target_table(targets, groups=groups, histories=histories, crossings=crossings)
    files = _write_table(df, time_to_target_markdown(df, experiment=title, machine=machine,
                                                     notes=notes, names=names),
                         out, "time_to_target")
    crossings.to_csv(out / "time_to_target_runs.csv", index=False)
    files.append(out / "time_to_target_runs.csv")
    wall = time_curves(histories, groups=groups, grid_points=grid_points)
    files.append(plot_time_curves(out / "qd_time_curves.png", eval_curves=eval_curves,
                                  wall_curves=wall, targets=targets,
                                  title=f"QD-score vs evaluations and wall time ({title})",
                                  names=names))
    time_curves_frame(wall).to_csv(out / "qd_time_curves.csv", index=False)
    files.append(out / "qd_time_curves.csv")
    return files, df, machine


def _at_evals(client, groups: Sequence[Group], budgets: Sequence[int], *, out: Path,
              title: str, alpha: float) -> list[Path]:
    """Writes the tables at equal real evaluations inside longer runs (``at_evals=``)."""
    histories = collect_at_histories(client, groups)
    tables, frames = [], []
    for n in budgets:
        at = groups_at(groups, n, histories)
        qd, sig = qd_table(at), significance_table(at, alpha=alpha)
        tables.append((n, qd, sig))
        frames.append(qd.assign(at_evals=n))
    md = at_evals_markdown(tables, experiment=title, alpha=alpha)
    return _write_table(pd.concat(frames, ignore_index=True), md, out, "at_evals")


def build_report(cfg: DictConfig, *, client=None) -> ReportOutcome:
    """Builds the report described by a :class:`~sasgen.report.config.ReportConfig`.

    Args:
        cfg: The report settings.
        client: An ``MlflowClient`` (default: one for ``cfg.tracking_uri``).

    Raises:
        LookupError: When an experiment does not exist or has no finished job run.
    """
    for key, allowed in (("heatmap_run", ("first_seed", "best")),
                         ("heatmap_scale", ("range", "data"))):
        if cfg[key] not in allowed:
            raise ValueError(f"{key} must be one of {list(allowed)}, got {cfg[key]!r}")
    specs = [parse_target(t) for t in cfg.get("target", [])]
    client = client or client_for(str(cfg.tracking_uri), must_exist=True)
    experiments = experiments_of(cfg)
    if not experiments:
        raise LookupError("experiment= names no MLflow experiment")
    title = ", ".join(experiments)
    runs = fetch_runs(client, experiments, domains=list(cfg.domains), algos=list(cfg.algos),
                      group_by=list(cfg.group_by))
    if not runs:
        raise LookupError(f"no FINISHED job runs in MLflow experiment(s) {title}")
    pool = bool(cfg.pool_budgets)
    names = Names.of(runs)  # this report's labels and order: from its runs only
    groups = group_runs(runs, domains=list(cfg.domains), algos=list(cfg.algos),
                        domain_order=list(cfg.domain_order), split_budgets=not pool,
                        names=names)
    warnings = mixed_budget_warnings(runs, pooled=pool)
    for w in warnings:
        log.warning("%s", w)
    check_references(specs, groups=groups)
    out = Path(cfg.out) if cfg.out else Path("reports") / experiments[0]
    out.mkdir(parents=True, exist_ok=True)
    log.info("%d runs in %d groups -> %s", len(runs), len(groups), out)

    infos = {}
    for domain in dict.fromkeys(g.domain for g in groups):
        first = next(g.runs[0] for g in groups if g.domain == domain)
        infos[domain] = domain_info(client, first)

    files: list[Path] = []
    qd = qd_table(groups)
    files += _write_table(qd, qd_markdown(qd, experiment=title, warnings=warnings, names=names),
                          out, "qd_table")
    sig = significance_table(groups, alpha=float(cfg.alpha))
    files += _write_table(sig, significance_markdown(
        sig, experiment=title, alpha=float(cfg.alpha), skipped=incomparable_pairs(groups),
        names=names), out, "significance")
    sur = logged_surrogate_table(groups, measure_names={d: i.measure_names
                                                        for d, i in infos.items()})
    files += _write_table(sur, surrogate_markdown(
        sur, title=f"Surrogate errors, final logged metrics ({title})",
        note="Mean ± SE over seeds of each run's last `surrogate/...` metrics: the errors of "
             "its final surrogate on the last batch of scenarios it chose (before training on "
             "them). Objective MAE in the objective's units (regularized objective). The "
             "paper's cross-run procedure (App. B.1) is `python -m sasgen.report."
             "surrogate_table`.", names=names,
        objective_units={d: i.objective_unit for d, i in infos.items()}),
        out, "surrogate_logged")

    curves = collect_curves(client, groups, grid_points=int(cfg.grid_points))
    files.append(plot_curves(curves, out / "qd_curves.png",
                             title=f"QD-score vs evaluations ({title})", names=names))
    curves_frame(curves).to_csv(out / "qd_curves.csv", index=False)
    files.append(out / "qd_curves.csv")
    at = [int(n) for n in cfg.get("at_evals", [])]
    if at:
        files += _at_evals(client, groups, at, out=out, title=title, alpha=float(cfg.alpha))
    ttt, summary = None, ""
    if specs:
        more, ttt, machine = _time_to_target(client, groups, specs, eval_curves=curves,
                                             out=out, title=title,
                                             grid_points=int(cfg.grid_points), names=names)
        files += more
        summary = _target_summary(ttt, machine, names)

    panels = heatmap_panels(client, groups, infos, how=str(cfg.heatmap_run))
    if panels:
        files.append(plot_heatmap_grid(panels, out / "heatmaps.png", scale=str(cfg.heatmap_scale),
                                       title=f"Final archives ({title}, {cfg.heatmap_run} run)",
                                       names=names))
        for domain in dict.fromkeys(p.domain for p in panels):
            sub = [p for p in panels if p.domain == domain]
            files.append(plot_heatmap_grid(sub, out / f"heatmaps_{domain}.png",
                                           scale=str(cfg.heatmap_scale),
                                           title=f"Final archives, {names.domain(domain)}",
                                           names=names))
        # The same heatmaps, each a link to its run's scenario explorer (sasgen.inspect.explore).

        files.append(write_heatmap_index(client, panels, groups, how=str(cfg.heatmap_run),
                                         path=out / "heatmaps.html", title=f"Final archives "
                                         f"({title}, {cfg.heatmap_run} run)",
                                         tracking_uri=str(cfg.tracking_uri),
                                         scale=str(cfg.heatmap_scale), names=names))
    index = out / "README.md"
    index.write_text(_index(title, groups, files, names, warnings, summary))
    files.insert(0, index)

    run_id = None
    if cfg.log_to_mlflow:
        exp_id = client.get_experiment_by_name(experiments[0]).experiment_id
        params = {k: v for k, v in OmegaConf.to_container(cfg, resolve=True).items()}
        run_id = log_report_run(client, experiment_id=exp_id, files=files, name="report",
                                kind="qd", params=params,
                                tags={"report.runs": str(len(runs)),
                                      "report.experiments": title})
        log.info("report run %s", run_id)
    return ReportOutcome(out=out, files=files, run_id=run_id, groups=groups, qd=qd,
                         significance=sig, surrogate=sur, warnings=warnings,
                         time_to_target=ttt)

