"""SAS and DSAS: surrogate-assisted scenario generation (paper App. A, Algorithm 1).

Outer loop (`docs/algorithms.md` §4): 100 uniform initial evaluations; then per outer iteration
(a) retrain the surrogate on every successful real evaluation, (b) run ``inner_itrs`` QD
iterations on the surrogate in a fresh surrogate archive with fresh emitters (CMA-MAE for SAS,
CMA-MAEGA with surrogate gradients for DSAS, `docs/algorithms.md` §5), (c) downsample the surrogate
archive to one uniformly drawn elite per block, (d) evaluate the picks for real, add them to
the final archive and the dataset. The run stops at exactly ``budget`` evaluations.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from ribs.schedulers import Scheduler

from sasgen.algorithms.base import FAILED_OBJECTIVE, SearchAlgorithm
from sasgen.algorithms.model_free import ES_KEYS, EvolutionStrategySettings
from sasgen.algorithms.projection import outer_loop_seconds
from sasgen.config import choice, require, surrogate_settings
from sasgen.config.schemas import GradOpt, Pipeline, ZeroParent
from sasgen.domains.base import Domain, ScenarioResult
from sasgen.eval.base import Evaluator
from sasgen.qd.archives import make_scheduler_archive
from sasgen.qd.downsample import downsample_elites, evaluation_batch
from sasgen.qd.emitters import cma_emitters
from sasgen.qd.fast import single_blas_thread
from sasgen.qd.patience import BlockPatience
from sasgen.surrogates.metrics import prediction_errors

__all__ = ["DSAS", "SAS", "SurrogateAssistedSearch", "SurrogateAssistedSettings",
           "surrogate_errors"]

#: Keys of the surrogate-assisted outer loop.
SURROGATE_KEYS = ("surrogate", "algo.inner_itrs", "algo.initial_sols", "algo.downsample",
                  "algo.evals_per_itr", "algo.inner_patience", "algo.inner_tol", "algo.pipeline",
                  "domain.downsample_dims")
#: Keys of DSAS's gradient arborescence emitters.
DSAS_KEYS = ("algo.lr", "algo.grad_opt", "algo.normalize_grad", "algo.zero_parent")


@dataclasses.dataclass
class SurrogateAssistedSettings(EvolutionStrategySettings):
    """Settings of SAS and DSAS (`docs/algorithms.md` §3.2-§3.3, §4): the emitters', the outer
    loop's and DSAS's gradient arborescence. One schema for both, because the presets
    (``experiment=fast``, ``cpu_preset``) set DSAS's ``zero_parent`` for either; SAS reads
    none of the gradient settings, and its params leave them out (:attr:`SAS.config_keys`)."""

    # Gradient arborescence (DSAS)
    lr: float = 1.0
    grad_opt: GradOpt = GradOpt.gradient_ascent
    normalize_grad: bool = True
    # CMA-MAEGA zero-parent quirk (paper App. A; README, "Deviations").
    zero_parent: ZeroParent = ZeroParent.keep
    # Surrogate-assisted outer loop
    inner_itrs: int = 10_000
    initial_sols: int = 100
    downsample: bool = True
    # Real evaluations per outer iteration: null = the paper's rule (one pick per downsample
    # block); N = N per retrain (sasgen/qd/downsample.py evaluation_batch; docs/extending.md).
    evals_per_itr: int | None = None
    # Inner-loop patience (sasgen/qd/patience.py): stop an inner loop after this many inner
    # iterations in a row in which no downsample block was newly occupied and no block's best
    # prediction rose by more than inner_tol * domain.objective_norm; null = always inner_itrs
    # (the paper). inner_itrs stays the cap.
    inner_patience: int | None = None
    inner_tol: float = 0.01
    # Retrain beside the inner loop on the second core, one outer iteration stale
    # (sasgen/algorithms/pipeline.py): off (the paper) | process | inline.
    pipeline: Pipeline = Pipeline.off

log = logging.getLogger("sasgen")

#: Inner iterations of the first inner loop after which the run's projected hours are logged.
PROJECT_AFTER_INNER = 20


def surrogate_errors(
    predicted: np.ndarray, results: list[ScenarioResult], *, domain: Domain, final_archive
) -> dict[str, float]:
    """Surrogate accuracy on freshly evaluated scenarios (paper Table 1): the `surrogate/...` metrics
    of one outer iteration, computed by :func:`~sasgen.surrogates.metrics.prediction_errors`.

    Args:
        predicted: Raw model outputs ``(n, 1 + M)`` = [objective/N, m1, ..., mM] for the
            scenarios (the domain's ``M`` final-archive measures).
        results: Their real results (failed ones are ignored).
        domain: For N and the measure names.
        final_archive: For the grid cells (``M``-D ``index_of``).

    Returns:
        ``surrogate/mae_objective`` (seconds: the prediction times N against the regularized
        objective the model learns), ``surrogate/mae_<measure>``, ``surrogate/cell_hit``
        (fraction landing in their true final-archive cell) and ``surrogate/cell_manhattan``
        (mean |Δi1| + |Δi2| between predicted and true cells).
    """
    ok = [i for i, r in enumerate(results) if r.ok]
    if not ok:
        return {}
    norm = domain.objective_norm
    true = np.array([[results[i].search_objective / norm, *results[i].measures] for i in ok])
    err = prediction_errors(np.asarray(predicted, dtype=np.float64)[ok], true,
                            objective_norm=norm, archive=final_archive,
                            measure_names=domain.measure_names)
    return {f"surrogate/{k}": v for k, v in err.items()
            if k not in ("n", "n_finite") and not (k.startswith("cell_") and math.isnan(v))}


class SurrogateAssistedSearch(SearchAlgorithm):
    """The surrogate-assisted outer loop of SAS and DSAS (:class:`SAS`, :class:`DSAS`).

    Args:
        domain: The scenario domain.
        algo_cfg: The ``algo`` config (inner_itrs, initial_sols, emitter settings).
        surrogate_cfg: The ``surrogate`` config (architecture and training).
        budget: Total real evaluations.
        seed: Master seed.
        device: ``auto`` | ``cpu`` | ``cuda``.
    """

    def __init__(
        self, *, domain: Domain, algo_cfg: Any, surrogate_cfg: Any, budget: int, seed: int,
        device: str = "auto",
    ) -> None:
        super().__init__(domain=domain, algo_cfg=algo_cfg, budget=budget, seed=seed)
        from sasgen.surrogates import SurrogateDataset, SurrogateModel

        if int(self.algo_cfg.initial_sols) >= int(budget):
            log.warning("algo.initial_sols=%d is not below the budget of %d evaluations: the "
                        "run evaluates %d uniform samples and ends before any surrogate-guided "
                        "outer iteration", int(self.algo_cfg.initial_sols), int(budget),
                        int(budget))

        self.model = SurrogateModel(
            solution_dim=domain.solution_dim,
            occupancy_channels=domain.occupancy_channels,
            objective_norm=domain.objective_norm,
            cfg=surrogate_cfg,
            device=device,
            seed=seed + 420,
            num_measures=len(domain.measures),  # outputs: objective + every final measure
        )
        self.dataset = SurrogateDataset(
            solution_dim=domain.solution_dim, occupancy_channels=domain.occupancy_channels,
            reproduce_metadata_bug=bool(self.model.cfg["reproduce_metadata_bug"]),
            num_measures=len(domain.measures),
        )
        self.surrogate_archive = None
        self.totals = {"zero_parent": 0, "nonfinite_predictions": 0, "train_failures": 0,
                       "empty_archive_fallbacks": 0}
        self.device = str(device)
        self._iteration_start = 0.0
        self._trainer = None  # algo.pipeline's BackgroundTrainer, started on first use

    _NOT_STATE = SearchAlgorithm._NOT_STATE + ("_iteration_start", "_trainer")

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_trainer"] = None
        return state

    #: Whether the inner loop uses surrogate gradients (DSAS, CMA-MAEGA).
    dqd: bool = False
    scaled_search = True

    settings_schema = SurrogateAssistedSettings

    @classmethod
    def from_config(cls, cfg: Any, domain: Domain) -> SurrogateAssistedSearch:
        return cls(domain=domain, algo_cfg=cfg.algo, surrogate_cfg=cfg.surrogate,
                   budget=cfg.budget, seed=cfg.seed, device=str(cfg.device))

    @classmethod
    def check_config(cls, cfg: Any, domain: Domain) -> None:
        a = cls.settings(cfg.algo)
        require(a.inner_itrs > 0, "algo.inner_itrs", f"must be > 0, got {a.inner_itrs}")
        require(a.initial_sols > 0, "algo.initial_sols", f"must be > 0, got {a.initial_sols}")
        per_itr = a.get("evals_per_itr")
        require(per_itr is None or per_itr > 0, "algo.evals_per_itr",
                f"must be > 0 or null (the paper's rule: one per downsample block), got {per_itr}")
        patience = a.get("inner_patience")
        require(patience is None or patience > 0, "algo.inner_patience",
                f"must be > 0 or null (always algo.inner_itrs), got {patience}")
        tol = float(a.get("inner_tol", 0.01))
        require(math.isfinite(tol) and tol >= 0, "algo.inner_tol", f"must be >= 0, got {tol}")
        require(cfg.surrogate is not None, "surrogate",
                "the surrogate algorithms need a surrogate config (surrogate=occupancy|mlp)")
        settings = surrogate_settings(cfg.surrogate)
        require(settings["model"] != "occupancy" or domain.occupancy_channels > 0, "surrogate",
                f"the domain {domain.name!r} records no occupancy grids, so the occupancy "
                "surrogate cannot learn it; use surrogate=mlp")
        # The surrogate predicts the objective and every final measure: both networks take
        # any number >= 1 (the search archive's other dims come from surrogate_extra_measures).
        require(len(domain.measures) >= 1, "surrogate",
                f"the domain {domain.name!r} declares no measures; the surrogate predicts the "
                "objective and every final-archive measure, at least one")
        if settings["inference"]["dtype"] == "bfloat16":
            from sasgen.surrogates.device import bf16_conv_supported, resolve_device

            dev = resolve_device(choice(cfg.device))
            require(bf16_conv_supported(dev), "surrogate.inference.dtype",
                    f"bfloat16 convolutions are not supported on this {dev.type.upper()} "
                    "(oneDNN needs AMX or AVX512-BF16); use auto or float32")

    def load_state_dict(self, state: dict) -> None:
        """Continues a checkpoint on this run's ``device`` (a GPU checkpoint on a CPU and back).

        Raises:
            SurrogateError: The checkpoint's surrogate predicts another number of measures
                than this domain has.
        """
        from sasgen.surrogates import SurrogateError

        model = state.get("model")
        measures = getattr(model, "num_measures", None)
        if measures is not None and measures != len(self.domain.measures):
            raise SurrogateError(
                f"checkpoint surrogate predicts {measures} measure(s), the domain "
                f"{self.domain.name!r} has {len(self.domain.measures)}")
        device = self.device
        super().load_state_dict(state)
        self.device = device
        self.model.to(device)

    # ------------------------------------------------------------------ outer loop

    def step(self, evaluator: Evaluator) -> dict[str, float]:
        metrics: dict[str, float] = {}
        if self.itr == 1 or len(self.dataset) == 0:
            solutions = self.domain.sample_uniform(self.rng, min(int(self.algo_cfg.initial_sols), self.remaining))
            results = self.evaluate(evaluator, solutions)
            self.dataset.add_results(self.domain, solutions, results)
            metrics.update(self.batch_metrics(results))
            return metrics

        self._iteration_start = t0 = time.perf_counter()
        # algo.pipeline: retrain beside this inner loop, one outer iteration stale (the first
        # retrain runs before its inner loop, as in the paper).
        ahead = str(self.algo_cfg.get("pipeline", "off")) != "off" and self.model.rounds > 0
        if ahead:
            self._background().submit(self.model, self.dataset)
        else:
            metrics.update(self._train())
            metrics["time/train_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        inner = self._inner_loop()
        metrics.update(inner)
        metrics["time/inner_s"] = time.perf_counter() - t0

        picks = downsample_elites(self.surrogate_archive, self.domain.downsample_dims, self.rng) \
            if self.algo_cfg.downsample else self._all_elites()
        per_itr = self.algo_cfg.get("evals_per_itr")
        solutions = self.theta_scale.to_theta(evaluation_batch(
            picks, self.surrogate_archive, None if per_itr is None else int(per_itr)
        )[: self.remaining])
        metrics["surrogate/picks"] = float(len(picks["solution"]))
        if len(picks["solution"]):
            self.costs["picks"] = float(len(picks["solution"]))
        if len(solutions) == 0:
            # Nothing to evaluate (e.g. every prediction was non-finite): fall back to uniform
            # samples so that the run makes progress; counted.
            self.totals["empty_archive_fallbacks"] += 1
            log.warning("surrogate archive is empty; evaluating uniform samples instead")
            solutions = self.domain.sample_uniform(self.rng, min(int(self.algo_cfg.initial_sols), self.remaining))
        predicted = self.model.predict(self.domain.surrogate_input(np.array(solutions, copy=True)))
        results = self.evaluate(evaluator, solutions)
        metrics.update(surrogate_errors(predicted, results, domain=self.domain,
                                        final_archive=self.final_archive))
        self.dataset.add_results(self.domain, solutions, results)
        if ahead:
            t0 = time.perf_counter()
            metrics.update(self._take_background())
            metrics["time/train_wait_s"] = time.perf_counter() - t0
        metrics.update(self.batch_metrics(results))
        metrics.update({f"surrogate/total_{k}": float(v) for k, v in self.totals.items()})
        return metrics

    def _background(self):
        from sasgen.algorithms.pipeline import BackgroundTrainer

        if self._trainer is None:
            self._trainer = BackgroundTrainer(
                inline=str(self.algo_cfg.get("pipeline")) == "inline")
        return self._trainer

    def _take_background(self) -> dict[str, float]:
        """The retrain started at this outer iteration's start: its model replaces the one
        the inner loop used (a failed retrain keeps it, counted)."""
        model, losses, error = self._trainer.result()
        if error is not None:
            self.totals["train_failures"] += 1
            log.error("surrogate training failed, keeping the previous weights: %s", error)
            return {"surrogate/train_failed": 1.0}
        self.model = model.to(self.device)
        out = self._train_metrics(losses)
        out["time/train_s"] = float(losses.get("time_s", 0.0))
        return out

    def close(self) -> None:
        """Stops the background trainer of ``algo.pipeline=process``, if one was started."""
        if self._trainer is not None:
            self._trainer.close()
            self._trainer = None

    def _all_elites(self) -> dict[str, np.ndarray]:
        return self.surrogate_archive.data(["solution", "objective", "measures", "index"])

    def _train(self) -> dict[str, float]:
        from sasgen.surrogates import SurrogateError

        self.report_phase("train", 0, 1)
        try:
            losses = self.model.train(
                self.dataset, on_step=lambda done, total: self.report_phase("train", done, total))
        except SurrogateError as exc:
            self.totals["train_failures"] += 1
            log.error("surrogate training failed, keeping the previous weights: %s", exc)
            return {"surrogate/train_failed": 1.0}
        return self._train_metrics(losses)

    def _train_metrics(self, losses: dict[str, Any]) -> dict[str, float]:
        if not losses.get("skipped"):
            self.costs["train_row_s"] = losses["time_s"] / max(
                1, self.model.training_rows(int(losses["n_samples"])))
        return {f"surrogate/{k}": float(v) for k, v in losses.items()
                if isinstance(v, (int, float)) and math.isfinite(v)}

    # ------------------------------------------------------------------ inner loop

    def _make_scheduler(self) -> Scheduler:
        archive = make_scheduler_archive(
            self.domain.search_archive, solution_dim=self.domain.solution_dim,
            seed=int(self.rng.integers(2**31)),
        )
        seeds = self.rng.integers(0, 2**31 - 1, size=int(self.algo_cfg.num_emitters))
        emitters = cma_emitters(archive, algo_cfg=self.algo_cfg,
                                x0=self.theta_scale.to_search(self.domain.x0),
                                sigma0=self.domain.sigma0, seeds=seeds, gradients=self.dqd)
        self.surrogate_archive = archive
        return Scheduler(archive, emitters, add_mode="batch")

    def _guard(self, objective, measures, finite):
        bad = ~np.asarray(finite, dtype=bool)
        if bad.any():
            self.totals["nonfinite_predictions"] += int(bad.sum())
            objective = np.where(bad, FAILED_OBJECTIVE, objective)
            lows = np.array([lo for lo, _ in self.domain.search_archive.ranges])
            measures = np.where(bad[:, None], lows[None, :], measures)
        return objective, measures, int(bad.sum())

    def _inner_loop(self) -> dict[str, float]:
        from sasgen.surrogates import SurrogateScorer

        scorer = SurrogateScorer(self.model, self.domain)
        scheduler = self._make_scheduler()
        with single_blas_thread(), warnings.catch_warnings():
            # pyribs warns on every tell while the surrogate archive is still empty (all
            # predictions below threshold_min); that is expected early on.
            warnings.filterwarnings("ignore", message=".*was empty before adding solutions.*")
            nonfinite, done = self._run_inner(scheduler, scorer)
        zero = sum(getattr(e, "zero_parent_events", 0) for e in scheduler.emitters)
        self.totals["zero_parent"] += zero
        stats = self.surrogate_archive.stats
        return {
            "surrogate_archive/num_elites": float(stats.num_elites),
            "surrogate_archive/coverage": float(stats.coverage),
            "surrogate_archive/qd_score": float(stats.qd_score),
            "inner/iterations": float(done),
            "inner/zero_parent_events": float(zero),
            "inner/nonfinite_predictions": float(nonfinite),
            "inner/restarts": float(sum(getattr(e, "restarts", 0) for e in scheduler.emitters)),
        }

    def _run_inner(self, scheduler: Scheduler, scorer) -> tuple[int, int]:
        """Up to ``inner_itrs`` iterations of ask (+ DQD ask) -> surrogate -> tell, fewer when
        ``inner_patience`` stops the loop; returns (#non-finite predictions, #iterations)."""
        nonfinite, total = 0, int(self.algo_cfg.inner_itrs)
        patience = self.algo_cfg.get("inner_patience")
        watch = None if patience is None else BlockPatience(
            archive=scheduler.archive, downsample_dims=self.domain.downsample_dims,
            patience=int(patience),
            tol=float(self.algo_cfg.get("inner_tol", 0.01)) * self.domain.objective_norm)
        t0 = time.perf_counter()
        self.report_phase("inner", 0, total)
        done = 0
        for i in range(total):
            nonfinite += self._inner_step(scheduler, scorer)
            done = i + 1
            self.report_phase("inner", done, total)
            if done == PROJECT_AFTER_INNER and not self.costs.get("projected"):
                self._log_projection()
            if watch is not None and watch.update():
                break
        self.costs["inner_s"] = (time.perf_counter() - t0) / max(1, done)
        self.costs["inner_itrs"] = float(done)
        return nonfinite, done

    def _inner_step(self, scheduler: Scheduler, scorer) -> int:
        """One inner iteration (`docs/algorithms.md` §5); returns the number of non-finite predictions.

        The scheduler asks search coordinates; the surrogate scores θ (:attr:`theta_scale`), and
        DSAS's gradients go back w.r.t. the search coordinates (the chain rule).
        """
        nonfinite, scale = 0, self.theta_scale
        if self.dqd:
            sols = scheduler.ask_dqd()
            obj, meas, jac, finite = scorer.score_with_jacobian(scale.to_theta(sols))
            obj, meas, nb = self._guard(obj, meas, finite)
            jac = scale.jacobian(np.where(np.isfinite(jac), jac, 0.0))
            nonfinite += nb
            scheduler.tell_dqd(obj, meas, jac)
        sols = scheduler.ask()
        obj, meas, finite = scorer.score(scale.to_theta(sols))
        obj, meas, nb = self._guard(obj, meas, finite)
        scheduler.tell(obj, meas)
        return nonfinite + nb

    # ------------------------------------------------------------------ time left

    def eta_s(self, shown_evals: int) -> float | None:
        """Seconds left from the measured costs (:func:`outer_loop_seconds`): the phase running
        now at its live rate, then whole outer iterations; ``None`` until a retrain, an inner
        iteration and an evaluation have been timed."""
        c = self.costs
        eval_s = self.eval_rate(shown_evals)
        inner_s = self.phase_rate("inner") or c.get("inner_s")
        row_s = c.get("train_row_s")
        phase = self._phase[0] if self._phase is not None else None
        if phase == "train" and self.phase_rate("train") is not None:
            row_s = self.phase_rate("train") * self._phase[2] / max(
                1, self.model.training_rows(len(self.dataset)))
        if eval_s is None or inner_s is None or row_s is None:
            return None
        # The last inner loop's length: under inner_patience, fewer than inner_itrs.
        inner_itrs = int(c.get("inner_itrs", self.algo_cfg.inner_itrs))
        left_s, left_evals = 0.0, self.budget - self.evals
        if phase == "train":
            left_s = (self._phase[2] - self._phase[1]) * row_s * self.model.training_rows(
                len(self.dataset)) / max(1, self._phase[2])
        elif phase == "inner":
            left_s = (self._phase[2] - self._phase[1]) * inner_s
        elif phase == "evaluate":
            left_s = (self._phase[2] - (shown_evals - self.evals)) * eval_s
            left_evals -= self._phase[2]
        return outer_loop_seconds(
            left_evals=left_evals, dataset_size=len(self.dataset),
            picks=int(c.get("picks", self._blocks())), inner_itrs=inner_itrs, eval_s=eval_s,
            inner_s=inner_s, train_s=lambda n: row_s * self.model.training_rows(n),
            phase=phase, phase_left_s=left_s)

    def _blocks(self) -> int:
        return int(np.prod(self.domain.downsample_dims))

    def _log_projection(self) -> None:
        """Once, early in the first inner loop: the run's projected hours on this machine,
        with a warning and the preset when it is more than an hour."""
        self.costs["projected"] = 1.0
        eta = self.eta_s(self.evals)
        if eta is None:
            return
        total = self.elapsed_s + (time.perf_counter() - self._iteration_start) + eta
        c = self.costs
        span = f"{total / 3600:.1f} h" if total >= 3600 else f"{max(1, round(total / 60))} min"
        what = (f"projected: about {span} for {self.budget:,} evaluations on this "
                f"machine (measured: a retrain of {len(self.dataset)} samples "
                f"{c['train_row_s'] * self.model.training_rows(len(self.dataset)):.1f} s, "
                f"{1 / self.phase_rate('inner'):.1f} inner iterations/s, "
                f"{c['eval_s']:.3f} s per evaluation)")
        if total > 3600:
            log.warning("%s; experiment=fast runs in minutes (README, \"Fast preset\")", what)
        else:
            log.info("%s", what)

    # ------------------------------------------------------------------ artifacts

    def write_artifacts(self, output_dir: Path) -> list[tuple[Path, str]]:
        """Final surrogate weights and the dataset, so a run can be analysed later."""
        sdir = Path(output_dir) / "surrogate"
        sdir.mkdir(parents=True, exist_ok=True)
        model_path = sdir / "model.pt"
        self.model.save(model_path)
        data_path = sdir / "dataset.npz"
        self.dataset.save(data_path)
        return [(model_path, "surrogate"), (data_path, "surrogate")]


class SAS(SurrogateAssistedSearch):
    """SAS: the surrogate with a CMA-MAE inner loop (`docs/algorithms.md` §3.3)."""

    config_keys = ES_KEYS + SURROGATE_KEYS
    label = "SAS"
    report_rank = 1
    dqd = False


class DSAS(SurrogateAssistedSearch):
    """DSAS: the surrogate with a CMA-MAEGA inner loop on surrogate gradients
    (`docs/algorithms.md` §3.2)."""

    config_keys = ES_KEYS + SURROGATE_KEYS + DSAS_KEYS
    label = "DSAS"
    report_rank = 0
    dqd = True

    @classmethod
    def check_config(cls, cfg: Any, domain: Domain) -> None:
        super().check_config(cfg, domain)
        lr = cls.settings(cfg.algo).lr
        require(math.isfinite(float(lr)) and lr > 0, "algo.lr", f"must be > 0, got {lr}")
