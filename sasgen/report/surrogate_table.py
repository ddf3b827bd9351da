"""Cross-run surrogate errors, the paper's Table 1 procedure (App. B.1, `docs/surrogate.md` §6).

    python -m sasgen.report.surrogate_table experiment=<name> [tracking.uri=...] [out=...]

For every algorithm and domain with surrogate runs (artifacts ``surrogate/model.pt`` and
``surrogate/dataset.npz``), and every ordered pair of its runs A ≠ B, the final surrogate of run B
predicts the dataset of run A. Per pair: objective MAE in seconds (× N), MAE of each measure,
fraction of predictions in their true final-archive cell, mean Manhattan distance between the
predicted and the true cell. Writes ``surrogate_pairs.csv`` (one row per pair) and
``surrogate_table.md`` / ``.csv`` (mean ± SE over the pairs) to ``out`` and as artifacts of a new
``report`` run. Exit status 0 on success, 2 on a usage error or when nothing can be evaluated.
"""

from __future__ import annotations

import dataclasses
import logging
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sasgen.report.config import (
    SurrogateTableConfig,
    experiments_of,
    print_written,
    run_command,
)
from sasgen.report.domain_info import DomainInfo, domain_info
from sasgen.report.publish import log_report_run
from sasgen.report.runs import (
    Group,
    Names,
    RunRecord,
    client_for,
    download_artifact,
    fetch_runs,
    group_runs,
)
from sasgen.report.stats import mean_se
from sasgen.report.surrogate_eval import (
    DatasetLoader,
    ModelLoader,
    load_dataset,
    load_surrogate,
    predict_batched,
    prediction_errors,
)
from sasgen.report.tables import surrogate_columns, surrogate_markdown

__all__ = ["SurrogateTableOutcome", "aggregate_pairs", "build_surrogate_table", "cross_evaluate",
           "main"]

log = logging.getLogger("sasgen.report")

MODEL_ARTIFACT = "surrogate/model.pt"
DATASET_ARTIFACT = "surrogate/dataset.npz"


@dataclasses.dataclass
class SurrogateTableOutcome:
    """What :func:`build_surrogate_table` produced.

    Attributes:
        out: Output folder.
        files: Files written there.
        run_id: The report run (None when not logged).
        pairs: One row per (test run A, model run B).
        table: Mean ± SE over the pairs of each group.
    """

    out: Path
    files: list[Path]
    run_id: str | None
    pairs: pd.DataFrame
    table: pd.DataFrame


def _has_surrogate(client, run: RunRecord) -> bool:
    try:
        names = {f.path for f in client.list_artifacts(run.run_id, "surrogate")}
    except Exception:  # noqa: BLE001 - no such folder
        return False
    return MODEL_ARTIFACT in names and DATASET_ARTIFACT in names


def cross_evaluate(
    client,
    group: Group,
    info: DomainInfo,
    *,
    device: str = "cpu",
    batch_size: int = 1000,
    load_model: ModelLoader = load_surrogate,
    load_data: DatasetLoader = load_dataset,
) -> list[dict[str, object]]:
    """Errors of run B's surrogate on run A's dataset for every ordered pair A ≠ B of a group."""
    from sasgen.qd.archives import make_archive

    if info.domain is not None:
        spec = info.domain.final_archive
    else:
        from sasgen.domains.base import ArchiveSpec

        spec = ArchiveSpec(dims=info.dims, ranges=info.ranges)
    archive = make_archive(spec, solution_dim=1, seed=0)
    rows = []
    with tempfile.TemporaryDirectory(prefix="sasgen-surrogate-") as tmp:
        data, models = {}, {}
        for k, run in enumerate(group.runs):
            base = Path(tmp) / str(k)
            data[run.run_id] = load_data(download_artifact(client, run.run_id, DATASET_ARTIFACT,
                                                           base / "d"))
            models[run.run_id] = load_model(download_artifact(client, run.run_id, MODEL_ARTIFACT,
                                                              base / "m"), device)
        for a in group.runs:
            inputs, targets = data[a.run_id]
            for b in group.runs:
                if a.run_id == b.run_id:
                    continue
                pred = predict_batched(models[b.run_id], inputs, batch_size)
                err = prediction_errors(pred, targets[:, : pred.shape[1]],
                                        objective_norm=info.objective_norm, archive=archive,
                                        measure_names=info.measure_names)
                rows.append({"domain": group.domain, "algo": group.algo, "label": group.label,
                             "test_run": a.run_id, "test_seed": a.seed, "model_run": b.run_id,
                             "model_seed": b.seed, **err})
    return rows


def aggregate_pairs(pairs: pd.DataFrame, measure_names: dict[str, Sequence[str]]) -> pd.DataFrame:
    """Mean ± SE over the pairs of each (domain, label), in the columns of the Table 1 markdown."""
    rows = []
    for (domain, label), sub in pairs.groupby(["domain", "label"], sort=False):
        names = list(measure_names.get(domain, ()))
        row: dict[str, object] = {"domain": domain, "algo": sub["algo"].iloc[0], "label": label,
                                  "n": len(sub),
                                  "n_runs": len(set(sub["test_run"]) | set(sub["model_run"]))}
        row["mae_objective_mean"], row["mae_objective_se"], _ = mean_se(sub["mae_objective"])
        for i, name in enumerate(names, start=1):
            row[f"measure_{i}"] = name
            row[f"mae_measure_{i}_mean"], row[f"mae_measure_{i}_se"], _ = mean_se(
                sub[f"mae_{name}"])
        row["cell_hit_mean"], row["cell_hit_se"], _ = mean_se(sub["cell_hit"])
        row["manhattan_mean"], row["manhattan_se"], _ = mean_se(sub["cell_manhattan"])
        rows.append(row)
    return pd.DataFrame(rows, columns=surrogate_columns(["domain", "algo", "label", "n", "n_runs"],
                                                        rows))


def build_surrogate_table(
    cfg: DictConfig,
    *,
    client=None,
    load_model: ModelLoader = load_surrogate,
    load_data: DatasetLoader = load_dataset,
) -> SurrogateTableOutcome:
    """Runs the cross-run evaluation described by a :class:`SurrogateTableConfig`.

    Args:
        cfg: The settings.
        client: An ``MlflowClient`` (default: one for ``cfg.tracking_uri``).
        load_model: ``(path, device) -> predictor`` (default :func:`load_surrogate`).
        load_data: ``path -> (inputs, targets)`` (default :func:`load_dataset`).

    Raises:
        LookupError: When no group has two runs with surrogate artifacts.
    """
    client = client or client_for(str(cfg.tracking_uri), must_exist=True)
    experiments = experiments_of(cfg)
    title = ", ".join(experiments)
    runs = fetch_runs(client, experiments, domains=list(cfg.domains), algos=list(cfg.algos),
                      group_by=list(cfg.group_by))
    runs = [r for r in runs if _has_surrogate(client, r)]
    names = Names.of(runs)
    groups = [g for g in group_runs(runs, domains=list(cfg.domains), algos=list(cfg.algos),
                                       domain_order=list(cfg.domain_order), names=names)
              if len(g.runs) >= 2]
    if not groups:
        raise LookupError(f"no algorithm/domain in {title} has two finished runs with "
                          f"{MODEL_ARTIFACT} and {DATASET_ARTIFACT}")
    infos = {d: domain_info(client, next(g.runs[0] for g in groups if g.domain == d))
             for d in dict.fromkeys(g.domain for g in groups)}
    rows = []
    for g in groups:
        log.info("%s/%s: %d runs, %d pairs", g.domain, g.label, len(g.runs),
                 len(g.runs) * (len(g.runs) - 1))
        rows += cross_evaluate(client, g, infos[g.domain], device=str(cfg.device),
                               batch_size=int(cfg.batch_size), load_model=load_model,
                               load_data=load_data)
    pairs = pd.DataFrame(rows)
    table = aggregate_pairs(pairs, {d: i.measure_names for d, i in infos.items()})

    out = Path(cfg.out) if cfg.out else Path("reports") / experiments[0]
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "surrogate_table.md", out / "surrogate_table.csv", out / "surrogate_pairs.csv"]
    files[0].write_text(surrogate_markdown(
        table, title=f"Surrogate prediction errors across runs ({title})",
        note="Paper Table 1 procedure (App. B.1): for each ordered pair of runs A ≠ B of the same "
             "algorithm and domain, run B's final surrogate predicts run A's dataset (targets: "
             "regularized objective / N and the measures). Mean ± SE over the pairs (n); "
             "objective MAE in the objective's units; cell hit = fraction of predictions in "
             "their true final-archive cell; Manhattan distance between predicted and true "
             "cells.", names=names,
        objective_units={d: i.objective_unit for d, i in infos.items()}))
    table.to_csv(files[1], index=False)
    pairs.to_csv(files[2], index=False)
    run_id = None
    if cfg.log_to_mlflow:
        exp_id = client.get_experiment_by_name(experiments[0]).experiment_id
        run_id = log_report_run(client, experiment_id=exp_id, files=files,
                                name="surrogate-table", kind="surrogate_table",
                                params=OmegaConf.to_container(cfg, resolve=True),
                                tags={"report.experiments": title})
    return SurrogateTableOutcome(out=out, files=files, run_id=run_id, pairs=pairs, table=table)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    ran = run_command(argv, schema=SurrogateTableConfig, section="surrogate_table", doc=__doc__,
                      command="python -m sasgen.report.surrogate_table", build=build_surrogate_table)
    if isinstance(ran, int):
        return ran
    cfg, outcome = ran
    print(f"surrogate table of {cfg.experiment}: {len(outcome.pairs)} pairs -> {outcome.out}")
    print_written(outcome.files, outcome.run_id)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
