"""One experiment, top to bottom: config -> domain + algorithm -> evaluations -> archives -> tracker.

:func:`run` executes what :mod:`sasgen.assembly` composed (the validated config, the domain and
the algorithm, built once): ``python -m sasgen`` hands it an :class:`~sasgen.assembly.Assembly`;
tests call it directly with a composed config and a temporary output directory, which it
assembles first.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import os
import signal
import threading
import time
import uuid
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sasgen.algorithms.base import SearchAlgorithm, algorithm_dependent_keys
from sasgen.algorithms.registry import algorithm_class, builtin_algorithm_classes
from sasgen.assembly import Assembly, assemble, build_algorithm
from sasgen.checkpoint import save_checkpoint
from sasgen.domains import Domain
from sasgen.threads import cpu_model
from sasgen.tracking import Progress, Sink, Tracker, build_sinks
from sasgen.tracking.base import RUN_UID_TAG, flatten, metric_rows

__all__ = ["run", "build_algorithm", "end_of_run_message", "RunResult", "RunInterrupted",
           "ITR_METRIC"]

log = logging.getLogger("sasgen")

#: The outer iteration, logged as a metric of its own: the metric step is the number of real
#: evaluations so far, so that runs of different batch sizes line up (paper Sec. 5 compares
#: QD-scores at equal numbers of evaluations).
ITR_METRIC = "outer_itr"


@dataclasses.dataclass
class RunResult:
    """What a finished run leaves behind."""

    algorithm: SearchAlgorithm
    output_dir: Path
    run_id: str | None
    metrics: dict[str, float]


#: Settings of Dask evaluation only.
_DASK_ONLY = ("eval.address", "eval.scheduler_file", "eval.dashboard", "eval.host",
              "eval.cluster", "eval.jobs", "eval.cores", "eval.memory", "eval.walltime",
              "eval.queue", "eval.wait_s")


def machine_tags() -> dict[str, str]:
    """What the run's times were measured on: the CPU model and its logical CPUs."""
    return {"sasgen.cpu_model": cpu_model(), "sasgen.cpu_count": str(os.cpu_count() or 0)}


def domain_facts(domain: Domain) -> dict[str, Any]:
    """The domain's own facts a run logs beside its config (``facts.*`` params), so that reports
    read them without rebuilding the domain: θ, measures, objective and occupancy grids."""
    return {
        "facts.solution_dim": domain.solution_dim,
        "facts.theta": list(domain.theta_names),
        "facts.measures": [m.axis_label for m in domain.measures],
        "facts.objective": domain.objective.axis_label,
        "facts.objective_unit": domain.objective.unit,
        "facts.objective_range": list(domain.objective_range),
        "facts.max_time": domain.objective.max_time,
        "facts.occupancy": list(domain.occupancy_names),
    }


def algorithm_facts(algo_cls: type[SearchAlgorithm]) -> dict[str, Any]:
    """The algorithm class's own facts a run logs (``facts.*`` params), so that reports name
    and order an algorithm from outside the package without its code: its label and rank."""
    facts: dict[str, Any] = {}
    if algo_cls.label is not None:
        facts["facts.algo_label"] = algo_cls.label
    if algo_cls.report_rank is not None:
        facts["facts.algo_rank"] = algo_cls.report_rank
    return facts


def _params(cfg: DictConfig, domain: Domain | None = None,
            algo_cls: type[SearchAlgorithm] | None = None) -> dict:
    """The run's MLflow params: the flattened, resolved config, less what does not apply, and
    the facts of the domain and of the algorithm (:func:`domain_facts`,
    :func:`algorithm_facts`).

    Left out: the algorithm-dependent settings (:func:`algorithm_dependent_keys` of the
    built-in algorithms and the run's own) the run's algorithm does not read (its
    :attr:`~SearchAlgorithm.config_keys`: no ``surrogate.*`` for the model-free baselines),
    and the Dask settings of a local run.
    """
    algo_cls = algo_cls or algorithm_class(cfg.algo)
    container = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    # every setting of the algorithm's schema (typed already in a run's config)
    container["algo"] = OmegaConf.to_container(algo_cls.settings(cfg.algo), resolve=True,
                                               enum_to_str=True)
    flat = flatten(container)
    dependent = algorithm_dependent_keys(*builtin_algorithm_classes(), algo_cls)
    unused = tuple(k for k in dependent if k not in algo_cls.config_keys)
    if str(cfg.eval.kind) != "dask":
        unused += _DASK_ONLY
    params = {k: v for k, v in flat.items()
              if not any(k == u or k.startswith(u + ".") for u in unused)}
    if domain is not None:
        params.update(domain_facts(domain))
    params.update(algorithm_facts(algo_cls))
    return params


def _replay_local_record(sink: Sink, cfg: DictConfig, domain: Domain, output_dir: Path,
                         algo: SearchAlgorithm) -> None:
    """Fills a new MLflow run (its store lost the resumed run) from the local record: params,
    tags and every metric row of ``metrics.jsonl`` up to the checkpoint's iteration."""
    sink.log_params(_params(cfg, domain, type(algo)))
    sink.set_tags({"output_dir": str(output_dir), "resumed_at_itr": str(algo.itr)})
    path = output_dir / "metrics.jsonl"
    if path.exists():
        for step, metrics in metric_rows(path):
            if metrics.get(ITR_METRIC, 0) <= algo.itr:
                sink.log_metrics(metrics, step)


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
        algo.theta_scale.frame_to_theta(search.data(return_type="pandas")).to_parquet(path)
        out.append((path, "archive"))
    hdir = output_dir / "heatmaps"
    hdir.mkdir(exist_ok=True)
    domain = algo.domain
    lo, hi = domain.objective_range
    path = save_archive_heatmap(
        algo.final_archive, hdir / "final_archive.png",
        title=f"{cfg.algo.name} on {cfg.domain.name} (seed {cfg.seed}): "
              f"QD-score {algo.final_archive.stats.qd_score:.1f}",
        measure_names=[m.axis_label for m in domain.measures],
        objective_name=domain.objective.axis_label,
        vmin=lo, vmax=hi,
    )
    # 1 or 2 measures: pyribs' heatmap; 3+: the grid of 2-D max-projections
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


def end_of_run_message(algo: SearchAlgorithm, metrics: dict[str, float], output_dir: Path,
                       where: list[str]) -> str:
    """The end-of-run lines: results, the run folder, and where the tracked run is and how to
    open it (the MLflow run id, its experiment and the UI address of the run)."""
    lines = [f"done: {algo.evals} evaluations ({algo.failed} failed), QD-score "
             f"{metrics['archive/qd_score']:.2f}, coverage {metrics['archive/coverage']:.3f}",
             f"run folder: {output_dir}"]
    for text in where:
        lines.extend(text.splitlines())
    return "\n  ".join(lines)


class _Terminated(KeyboardInterrupt):
    """SIGTERM (e.g. ``kill``, a scheduler's stop): ends the run like Ctrl-C, run KILLED."""


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C (SIGINT) or SIGTERM. Every finished outer iteration is in the
    run folder's checkpoint; ``python -m sasgen`` prints :meth:`message` and exits with
    :attr:`exit_status` (130 for SIGINT, 143 for SIGTERM, the shell's 128 + signal number).

    Attributes:
        signal: ``"SIGINT"`` or ``"SIGTERM"``.
        itr: Outer iterations finished (and checkpointed, with ``checkpoint=true``).
        evals: Real evaluations finished by then.
        budget: The run's budget.
        output_dir: The run folder, the one ``resume=`` takes.
        run_id: The tracked run, now marked KILLED (``None`` without tracking).
        checkpointed: Whether the run wrote checkpoints (``checkpoint=true``).
    """

    def __init__(self, *, signal: str, itr: int, evals: int, budget: int, output_dir: Path,
                 run_id: str | None, checkpointed: bool) -> None:
        super().__init__(signal)
        self.signal, self.itr, self.evals, self.budget = signal, itr, evals, budget
        self.output_dir, self.run_id, self.checkpointed = output_dir, run_id, checkpointed

    @property
    def exit_status(self) -> int:
        return 143 if self.signal == "SIGTERM" else 130

    def message(self, resume_command: str) -> str:
        """One line: where the run stopped, its KILLED tracked run, and how to go on."""
        tracked = f"MLflow run {self.run_id} marked KILLED; " if self.run_id else ""
        if not self.checkpointed:
            return (f"sasgen: {self.signal}: stopped after outer iteration {self.itr} "
                    f"({self.evals}/{self.budget} evaluations); {tracked}checkpoint=false, so "
                    f"it cannot be resumed (run folder {self.output_dir})")
        return (f"sasgen: {self.signal}: stopped after outer iteration {self.itr} "
                f"({self.evals}/{self.budget} evaluations, all checkpointed); {tracked}"
                f"resume with: {resume_command}")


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
    cfg: DictConfig | Assembly,
    *,
    output_dir: str | os.PathLike | None = None,
    extra_sinks: list[Sink] | None = None,
    tags: dict[str, str] | None = None,
    launcher: Any = None,
    validated: bool = False,
) -> RunResult:
    """Runs (or resumes) one experiment.

    Args:
        cfg: What :func:`sasgen.assembly.assemble` composed, or a composed config
            (``Config`` schema), which is assembled here first.
        output_dir: Where this run writes everything (Hydra's runtime output dir); with a
            config only (an :class:`~sasgen.assembly.Assembly` holds its own).
        extra_sinks: Additional tracker sinks (tests use :class:`MemorySink`).
        tags: Extra run tags (``python -m sasgen`` adds the Hydra overrides).
        launcher: With a config: the Hydra launcher config of a multirun job; sizes the job's
            thread pools (:mod:`sasgen.threads`).
        validated: With a config: its services were checked already, so
            :func:`~sasgen.assembly.validate` checks its values only.
    """
    if isinstance(cfg, Assembly):
        if output_dir is not None or launcher is not None:
            raise TypeError("run(): an Assembly holds its output_dir and threads already")
        assembly = cfg
    else:
        if output_dir is None:
            raise TypeError("run(): a config needs output_dir")
        assembly = assemble(cfg, output_dir=output_dir, launcher=launcher,
                            check_services=not validated)
    cfg, domain, algo = assembly.cfg, assembly.domain, assembly.algorithm
    output_dir, run_id = assembly.output_dir, assembly.run_id
    threads, threads_source = assembly.threads, assembly.threads_source
    output_dir.mkdir(parents=True, exist_ok=True)

    tracker = Tracker(build_sinks(cfg, output_dir, run_id) + list(extra_sinks or []))
    replaced = [s for s in tracker.sinks if getattr(s, "replaces", None)]
    if replaced:
        _replay_local_record(replaced[0], cfg, domain, output_dir, algo)
    if run_id is None:
        tracker.log_params(_params(cfg, domain, type(algo)))
        # RUN_UID_TAG names the run in every store it reaches (the live one, and any
        # ``python -m sasgen.tracking.upload`` of its folder), so an upload skips it there
        tracker.set_tags({"output_dir": str(output_dir), "status": "running",
                          RUN_UID_TAG: uuid.uuid4().hex,
                          "threads": str(threads), "threads_source": threads_source,
                          **machine_tags(), **(tags or {})})
        if not algo.itr:
            tracker.log_metrics({**algo.metrics(), ITR_METRIC: 0}, step=0)
    else:
        tracker.set_tags({"resumed_at_itr": algo.itr, "status": "running",
                          "threads": str(threads), "threads_source": threads_source,
                          **machine_tags()})
    run_id = tracker.run_id

    progress = Progress(total=algo.budget, enabled=bool(cfg.progress), initial=algo.evals,
                        desc=f"{cfg.algo.name}/{cfg.domain.name} s{cfg.seed}", eta=algo.eta_s)
    algo.phase_hook = progress.phase if progress.active else None
    metrics: dict[str, float] = {}
    checkpoint_s = 0.0
    status = "FAILED"
    finished = (algo.itr, algo.evals)  # the last outer iteration logged and checkpointed
    previous_sigterm = _catch_sigterm()
    try:
        with progress.logging(), assembly.build_evaluator() as evaluator:
            evaluator.progress = progress.advance if progress.active else None
            while not algo.done:
                metrics = algo.iterate(evaluator)
                metrics["time/checkpoint_s"] = checkpoint_s
                metrics[ITR_METRIC] = algo.itr
                # Metrics first, then the checkpoint: a run killed in between redoes (and
                # re-logs, identically) this iteration instead of losing its metrics.
                tracker.log_metrics(metrics, step=algo.evals)
                if cfg.checkpoint:
                    t0 = time.perf_counter()
                    save_checkpoint(output_dir, {"algo": algo.state_dict(), "run_id": run_id,
                                                 "fingerprint": assembly.fingerprint})
                    checkpoint_s = time.perf_counter() - t0
                finished = (algo.itr, algo.evals)
                progress.set(algo.evals, qd=metrics["archive/qd_score"],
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
    except KeyboardInterrupt as exc:
        status = "KILLED"
        raise RunInterrupted(
            signal="SIGTERM" if isinstance(exc, _Terminated) else "SIGINT", itr=finished[0],
            evals=finished[1], budget=algo.budget, output_dir=output_dir, run_id=run_id,
            checkpointed=bool(cfg.checkpoint)) from None
    finally:
        if previous_sigterm is not None:
            signal.signal(signal.SIGTERM, previous_sigterm)
        algo.close()
        progress.close()
        tracker.set_tags({"status": status.lower()})
        tracker.finish(status)
    log.info("%s", end_of_run_message(algo, metrics, output_dir, tracker.where()))
    return RunResult(algorithm=algo, output_dir=output_dir, run_id=run_id, metrics=metrics)
