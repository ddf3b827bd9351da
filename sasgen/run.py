"""One experiment, top to bottom: config -> domain + algorithm -> evaluations -> archives -> tracker.

:func:`run` is what ``python -m sasgen`` calls with the composed Hydra config; tests call it
directly with a composed config and a temporary output directory.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sasgen.algorithms.base import SearchAlgorithm
from sasgen.checkpoint import config_fingerprint, load_checkpoint, save_checkpoint
from sasgen.config import AlgoKind, ConfigError, validate
from sasgen.domains import Domain, build_domain
from sasgen.eval import build_evaluator
from sasgen.threads import apply_threads, job_threads
from sasgen.tracking import JsonlSink, Progress, Sink, Tracker
from sasgen.tracking.base import flatten

__all__ = ["run", "build_algorithm", "RunResult", "PARENT_RUN_ENV"]

log = logging.getLogger("sasgen")

#: Environment variable through which a sweep's parent MLflow run reaches its jobs.
PARENT_RUN_ENV = "SASGEN_PARENT_RUN_ID"


@dataclasses.dataclass
class RunResult:
    """What a finished run leaves behind."""

    algorithm: SearchAlgorithm
    output_dir: Path
    run_id: str | None
    metrics: dict[str, float]


def build_algorithm(cfg: DictConfig, domain: Domain) -> SearchAlgorithm:
    """The search algorithm named by ``cfg.algo.kind``."""
    kind = AlgoKind(cfg.algo.kind)
    if kind in (AlgoKind.random, AlgoKind.map_elites, AlgoKind.cma_mae):
        from sasgen.algorithms.model_free import ModelFreeSearch

        return ModelFreeSearch(domain=domain, algo_cfg=cfg.algo, me_cfg=cfg.domain.map_elites,
                               budget=cfg.budget, seed=cfg.seed)
    from sasgen.algorithms.surrogate_assisted import SurrogateAssistedSearch

    return SurrogateAssistedSearch(domain=domain, algo_cfg=cfg.algo, surrogate_cfg=cfg.surrogate,
                                   budget=cfg.budget, seed=cfg.seed, device=str(cfg.device))


def _make_sinks(cfg: DictConfig, output_dir: Path, run_id: str | None) -> list[Sink]:
    sinks: list[Sink] = [JsonlSink(output_dir / "metrics.jsonl")]
    if cfg.tracking.enabled:
        from sasgen.tracking.mlflow_sink import MlflowSink

        name = cfg.tracking.run_name or f"{cfg.algo.name}-{cfg.domain.name}-s{cfg.seed}"
        sinks.append(
            MlflowSink(
                uri=str(cfg.tracking.uri),
                experiment=str(cfg.tracking.experiment),
                run_name=name,
                run_id=run_id,
                parent_run_id=os.environ.get(PARENT_RUN_ENV) or None,
                tags={"algo": cfg.algo.name, "domain": cfg.domain.name, "seed": str(cfg.seed)},
            )
        )
    return sinks


def _params(cfg: DictConfig) -> dict:
    """The run's MLflow params: the flattened, resolved config."""
    return flatten(OmegaConf.to_container(cfg, resolve=True, enum_to_str=True))


def _replay_local_record(sink: Sink, cfg: DictConfig, output_dir: Path, itr: int) -> None:
    """Fills a new MLflow run (its store lost the resumed run) from the local record: params,
    tags and every metric row of ``metrics.jsonl`` up to the checkpoint's iteration."""
    import json

    sink.log_params(_params(cfg))
    sink.set_tags({"output_dir": str(output_dir), "resumed_at_itr": str(itr)})
    path = output_dir / "metrics.jsonl"
    if path.exists():
        for line in path.read_text().splitlines():
            row = json.loads(line)
            step = int(row.pop("step"))
            if step <= itr:
                sink.log_metrics({k: float(v) for k, v in row.items() if v is not None}, step)


def _write_artifacts(algo: SearchAlgorithm, cfg: DictConfig, output_dir: Path) -> list[tuple[Path, str]]:
    """Writes the end-of-run artifacts and returns ``(path, artifact_dir)`` pairs."""
    from sasgen.viz import save_archive_heatmap

    out: list[tuple[Path, str]] = []
    adir = output_dir / "archive"
    adir.mkdir(parents=True, exist_ok=True)
    df = algo.final_archive.data(return_type="pandas")
    path = adir / "final_archive.parquet"
    df.to_parquet(path)
    out.append((path, "archive"))
    search = algo.search_archive
    if search is not None:
        path = adir / "search_archive.parquet"
        search.data(return_type="pandas").to_parquet(path)
        out.append((path, "archive"))
    hdir = output_dir / "heatmaps"
    hdir.mkdir(exist_ok=True)
    domain = algo.domain
    lo, hi = domain.objective_range
    path = save_archive_heatmap(
        algo.final_archive, hdir / "final_archive.png",
        title=f"{cfg.algo.name} on {cfg.domain.name} (seed {cfg.seed}): "
              f"QD-score {algo.final_archive.stats.qd_score:.1f}",
        measure_names=domain.measure_names, objective_name="objective", vmin=lo, vmax=hi,
    )
    out.append((Path(path), "heatmaps"))
    path = output_dir / "failures.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["itr", "eval_index", "seed", "reason", "solution"])
        for r in algo.failures:
            w.writerow([r.itr, r.eval_index, r.seed, r.reason, " ".join(f"{x:.6g}" for x in r.solution)])
    out.append((path, "failures"))
    path = output_dir / "config.yaml"
    path.write_text(OmegaConf.to_yaml(cfg, resolve=True))
    out.append((path, "config"))
    hydra_dir = output_dir / ".hydra"
    if hydra_dir.is_dir():
        out.append((hydra_dir, "config/hydra"))
    out.append((output_dir / "metrics.jsonl", "metrics"))
    out.extend(algo.write_artifacts(output_dir))
    return out


class _Terminated(KeyboardInterrupt):
    """SIGTERM (e.g. ``kill``, a scheduler's stop): ends the run like Ctrl-C, run KILLED."""


def _sigterm(signum: int, frame: Any) -> None:
    raise _Terminated(f"signal {signum}")


def _catch_sigterm() -> Any:
    """Turns SIGTERM into :class:`_Terminated` while a run is going (main thread only, and only
    where nobody else handles it, e.g. not under submitit); returns the previous handler."""
    if threading.current_thread() is not threading.main_thread():
        return None
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return None
    return signal.signal(signal.SIGTERM, _sigterm)


def run(
    cfg: DictConfig,
    *,
    output_dir: str | os.PathLike,
    extra_sinks: list[Sink] | None = None,
    tags: dict[str, str] | None = None,
    launcher: Any = None,
) -> RunResult:
    """Runs (or resumes) one experiment.

    Args:
        cfg: The composed config (``Config`` schema).
        output_dir: Where this run writes everything (Hydra's runtime output dir).
        extra_sinks: Additional tracker sinks (tests use :class:`MemorySink`).
        tags: Extra run tags (``python -m sasgen`` adds the Hydra overrides).
        launcher: The Hydra launcher config of a multirun job; sizes the job's thread pools
            (:mod:`sasgen.threads`).
    """
    validate(cfg, check_services=True)
    threads, threads_source = job_threads(cfg.get("threads"), launcher=launcher)
    apply_threads(threads)
    fingerprint = config_fingerprint(cfg)
    output_dir = Path(output_dir)
    run_id = None
    domain = build_domain(cfg.domain)
    if cfg.resume:
        output_dir = Path(str(cfg.resume))
        state = load_checkpoint(output_dir, fingerprint=fingerprint)
        algo: SearchAlgorithm = state["algo"]
        algo.attach(domain, device=str(cfg.device))
        run_id = state.get("run_id")
        log.info("resuming %s at iteration %d (%d evaluations done)", output_dir, algo.itr, algo.evals)
    else:
        used = [n for n in ("checkpoint.pkl", "metrics.jsonl", "DONE") if (output_dir / n).exists()]
        if used:
            raise ConfigError(
                f"invalid config: hydra.run.dir: {output_dir} already holds a run ({', '.join(used)}); "
                "refusing to mix two runs in one folder (resume it with resume=<dir>, or choose "
                "another folder)")
        algo = build_algorithm(cfg, domain)
    output_dir.mkdir(parents=True, exist_ok=True)

    tracker = Tracker(_make_sinks(cfg, output_dir, run_id) + list(extra_sinks or []))
    replaced = [s for s in tracker.sinks if getattr(s, "replaces", None)]
    if replaced:
        _replay_local_record(replaced[0], cfg, output_dir, algo.itr)
    if run_id is None:
        tracker.log_params(_params(cfg))
        tracker.set_tags({"output_dir": str(output_dir), "status": "running",
                          "threads": str(threads), "threads_source": threads_source,
                          **(tags or {})})
        if not algo.itr:
            tracker.log_metrics(algo.metrics(), step=0)
    else:
        tracker.set_tags({"resumed_at_itr": algo.itr, "status": "running",
                          "threads": str(threads), "threads_source": threads_source})
    run_id = tracker.run_id

    progress = Progress(total=algo.budget, enabled=bool(cfg.progress), initial=algo.evals,
                        desc=f"{cfg.algo.name}/{cfg.domain.name} s{cfg.seed}")
    metrics: dict[str, float] = {}
    checkpoint_s = 0.0
    status = "FAILED"
    previous_sigterm = _catch_sigterm()
    try:
        with build_evaluator(cfg.eval, cfg.domain) as evaluator:
            while not algo.done:
                before = algo.evals
                metrics = algo.iterate(evaluator)
                metrics["time/checkpoint_s"] = checkpoint_s
                # Metrics first, then the checkpoint: a run killed in between redoes (and
                # re-logs, identically) this iteration instead of losing its metrics.
                tracker.log_metrics(metrics, step=algo.itr)
                if cfg.checkpoint:
                    t0 = time.perf_counter()
                    save_checkpoint(output_dir, {"algo": algo, "run_id": run_id,
                                                 "fingerprint": fingerprint})
                    checkpoint_s = time.perf_counter() - t0
                progress.update(algo.evals - before, qd=metrics["archive/qd_score"],
                                cov=metrics["archive/coverage"])
                if not progress.active and algo.itr % 10 == 0:
                    log.info("itr %d: %d/%d evals, QD-score %.2f, coverage %.3f, %d failed",
                             algo.itr, algo.evals, algo.budget, metrics["archive/qd_score"],
                             metrics["archive/coverage"], algo.failed)
        metrics = algo.metrics()
        for path, adir in _write_artifacts(algo, cfg, output_dir):
            tracker.log_artifact(path, adir)
        (output_dir / "DONE").write_text(f"{algo.evals} evaluations\n")
        status = "FINISHED"
        log.info("done: %d evaluations (%d failed), QD-score %.2f, coverage %.3f -> %s",
                 algo.evals, algo.failed, metrics["archive/qd_score"],
                 metrics["archive/coverage"], output_dir)
    except KeyboardInterrupt:
        status = "KILLED"
        raise
    finally:
        if previous_sigterm is not None:
            signal.signal(signal.SIGTERM, previous_sigterm)
        progress.close()
        tracker.set_tags({"status": status.lower()})
        tracker.finish(status)
    return RunResult(algorithm=algo, output_dir=output_dir, run_id=run_id, metrics=metrics)
