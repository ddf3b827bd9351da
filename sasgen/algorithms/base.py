"""What every search algorithm shares: the final archive, real evaluations, failure records.

Data flows one way: the algorithm asks its emitters for scenarios, the evaluator simulates them,
successful results go to the final (ground-truth) archive with the raw objective and 2-D
measures, and the algorithm's own search archive gets the regularized objective (`docs/algorithms.md`
§6.1). Failed evaluations are counted, recorded with their reason and kept out of every archive.
"""

from __future__ import annotations

import abc
import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import MISSING, DictConfig, OmegaConf

from sasgen.domains.base import Domain, ScenarioResult
from sasgen.domains.scale import ThetaScale
from sasgen.eval.base import Evaluator
from sasgen.plugins import typed_settings
from sasgen.qd.archives import FINAL_EXTRA_FIELDS, archive_metrics, make_archive

__all__ = ["AlgoSettings", "FAILED_OBJECTIVE", "FailureRecord", "SearchAlgorithm",
           "algorithm_dependent_keys"]


@dataclasses.dataclass
class AlgoSettings:
    """What every algorithm's config holds (``conf/algo/<name>.yaml``).

    An algorithm's own schema subclasses this with its settings
    (:attr:`SearchAlgorithm.settings_schema`); the ``algo`` node is typed by it when the config
    is validated, so a mistyped key or a wrong type fails there, naming ``algo.<key>``.

    Attributes:
        _target_: Dotted path of the :class:`SearchAlgorithm` subclass (Hydra's convention,
            as a domain's).
        name: The algorithm's name in run names, tags and reports.
        num_emitters: Emitters of a scheduler (an algorithm with one, or none, ignores it).
        batch_size: Solutions each emitter asks per iteration (MAP-Elites takes the domain's).
    """

    _target_: str = MISSING
    name: str = MISSING
    num_emitters: int = 1
    batch_size: int = 100


#: Fields of :class:`AlgoSettings` every run reads: never left out of its params.
_IDENTITY = ("_target_", "name")


def algorithm_dependent_keys(*classes: type[SearchAlgorithm]) -> tuple[str, ...]:
    """The config keys (and sub-trees) whose use depends on the algorithm, derived from
    ``classes``: every ``algo.<field>`` of their settings schemas but the class and the name,
    and every key they declare in :attr:`~SearchAlgorithm.config_keys` (the domain's search
    settings, the surrogate). A run's params leave out those its own algorithm does not read.
    """
    keys: dict[str, None] = {}
    for cls in classes:
        keys.update((f"algo.{f.name}", None) for f in dataclasses.fields(cls.settings_schema)
                    if f.name not in _IDENTITY)
        keys.update((k, None) for k in cls.config_keys)
    return tuple(keys)

#: Objective told to a scheduler for a failed or skipped solution: far below threshold_min, so
#: it never enters the search archive and ranks last in every emitter (`docs/algorithms.md` §6.2).
FAILED_OBJECTIVE = -1000.0


@dataclasses.dataclass
class FailureRecord:
    """One failed evaluation (logged as the ``failures.csv`` artifact)."""

    itr: int
    eval_index: int
    seed: int
    reason: str
    solution: list[float]


class SearchAlgorithm(abc.ABC):
    """Base class of the QD search algorithms, named by ``algo._target_``
    (:mod:`sasgen.algorithms.registry`; `docs/extending.md` §5 adds one).

    Subclasses implement :meth:`step`, one outer iteration, and :meth:`from_config`. Resume
    uses the state contract: :meth:`state_dict` is everything the search needs to continue
    (picklable, no domain, no config), and :meth:`load_state_dict` puts it into an algorithm
    freshly built from the same config.

    Args:
        domain: The scenario domain.
        algo_cfg: The ``algo`` config node.
        budget: Total number of real evaluations.
        seed: Master seed; every random draw of the run flows from it.
    """

    #: The soft archive the search fills with the regularized objective (its solutions in the
    #: search coordinates, :attr:`theta_scale`), written at the end of a run in θ as
    #: ``archive/search_archive.parquet``; ``None`` for an algorithm without one in the
    #: real loop (SAS / DSAS keep theirs per outer iteration, on surrogate predictions).
    search_archive: Any = None

    #: The dataclass that types this algorithm's ``algo`` node (a subclass of
    #: :class:`AlgoSettings`, next to the class); its defaults are the settings' defaults.
    settings_schema: ClassVar[type[AlgoSettings]] = AlgoSettings

    #: The algorithm-dependent config keys (or sub-trees) this algorithm reads; the others of
    #: :func:`algorithm_dependent_keys` are not logged as the run's params.
    config_keys: ClassVar[tuple[str, ...]] = ()

    #: Whether the emitters search in the coordinates of ``domain.theta_scale``
    #: (:attr:`theta_scale`; the CMA-ES based algorithms); the others search θ itself.
    scaled_search: ClassVar[bool] = False

    #: How reports name the algorithm (tables, legends); ``None``: its ``algo.name``.
    label: ClassVar[str | None] = None
    #: Where reports list it among the algorithms of a domain, lowest first (the built-ins
    #: are 0-4, DSAS first); ``None``: after the ranked ones, alphabetically.
    report_rank: ClassVar[float | None] = None

    def __init__(self, *, domain: Domain, algo_cfg: Any, budget: int, seed: int) -> None:
        self.domain = domain
        self.algo_cfg = type(self).settings(algo_cfg)
        self.budget = int(budget)
        self.seed = int(seed)
        self.rng = np.random.default_rng(seed)
        #: The map between θ and the emitters' search coordinates (:mod:`sasgen.domains.scale`:
        #: the scheduler's archive holds those; every evaluation, record and other archive θ).
        self.theta_scale = domain.theta_scale if self.scaled_search else ThetaScale.identity()
        self.final_archive = make_archive(
            domain.final_archive,
            solution_dim=domain.solution_dim,
            seed=int(self.rng.integers(2**31)),
            extra_fields=FINAL_EXTRA_FIELDS,
        )
        self.itr = 0
        self.evals = 0
        self.failed = 0
        self.failures: list[FailureRecord] = []
        self.failure_counts: dict[str, int] = {}
        self.elapsed_s = 0.0
        self._last_eval_s = 0.0  # wall time of the last batch of real evaluations
        #: Called with ``(phase, done, total)`` as a phase of an outer iteration advances
        #: ("evaluate", and for SAS / DSAS "train" and "inner"); the progress bar's.
        self.phase_hook: Callable[[str, int, int], None] | None = None
        #: Measured costs for :meth:`eta_s` (seconds per evaluation, ...); not search state.
        self.costs: dict[str, float] = {}
        self._phase: tuple[str, int, int, float] | None = None

    def write_artifacts(self, output_dir: Path) -> list[tuple[Path, str]]:
        """Writes the algorithm's own end-of-run artifacts under ``output_dir``.

        Returns:
            ``(path, artifact_dir)`` pairs for the tracker; none by default.
        """
        return []

    # ------------------------------------------------------------------ config

    @classmethod
    def settings(cls, algo_cfg: Any) -> DictConfig:
        """The ``algo`` node typed by :attr:`settings_schema` (as it is, if typed already).

        Raises:
            ConfigError: On an unknown key, a wrong-typed or missing value, naming
                ``algo.<key>``.
        """
        if isinstance(algo_cfg, DictConfig):
            kind = OmegaConf.get_type(algo_cfg)
            if isinstance(kind, type) and issubclass(kind, cls.settings_schema):
                return algo_cfg
        return typed_settings(cls.settings_schema, algo_cfg, key="algo")

    @classmethod
    @abc.abstractmethod
    def from_config(cls, cfg: Any, domain: Domain) -> SearchAlgorithm:
        """Builds the algorithm from the composed run config (``cfg.algo``, ``budget``, ``seed``)."""

    @classmethod
    def check_config(cls, cfg: Any, domain: Domain) -> None:
        """Checks the values of the settings this algorithm reads, before any work starts
        (their types are its :attr:`settings_schema`'s; :func:`sasgen.assembly.validate` hands
        it the config with the ``algo`` node typed).

        Raises:
            ConfigError: Naming the key (:func:`sasgen.config.require`).
        """

    # ------------------------------------------------------------------ state

    #: Attributes that are not search state: given again by the config and the domain.
    _NOT_STATE: ClassVar[tuple[str, ...]] = ("domain", "algo_cfg", "phase_hook", "costs",
                                             "_phase", "theta_scale")

    def state_dict(self) -> dict[str, Any]:
        """The search state: archives, schedulers and emitters, generator states, counters
        (and for the surrogate algorithms the model and dataset). Picklable; holds neither
        the domain nor the config."""
        return {k: v for k, v in self.__dict__.items() if k not in self._NOT_STATE}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continues from :meth:`state_dict` of the same algorithm under the same config."""
        unknown = set(state) - set(self.__dict__)
        if unknown:
            raise ValueError(f"{type(self).__name__}: state of another algorithm "
                             f"(unknown entries {sorted(unknown)})")
        self.__dict__.update(state)

    def close(self) -> None:
        """Releases what the algorithm started (a process, a pool); the run calls it once,
        at its end, finished or not. The search state stays usable."""

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["domain"] = None
        state["phase_hook"] = None
        return state

    # ------------------------------------------------------------------ progress

    def report_phase(self, phase: str, done: int, total: int) -> None:
        """``done`` of ``total`` units of ``phase`` are finished (the phase starts at 0)."""
        now = time.perf_counter()
        if done == 0 or self._phase is None or self._phase[0] != phase:
            self._phase = (phase, int(done), int(total), now)
        else:
            self._phase = (phase, int(done), int(total), self._phase[3])
        if self.phase_hook is not None:
            self.phase_hook(phase, int(done), int(total))

    def phase_rate(self, phase: str) -> float | None:
        """Seconds per unit of ``phase`` while it runs (``None`` before its first unit)."""
        if self._phase is None or self._phase[0] != phase or self._phase[1] <= 0:
            return None
        return (time.perf_counter() - self._phase[3]) / self._phase[1]

    def eta_s(self, shown_evals: int) -> float | None:
        """Seconds left to the budget from measured rates (``None`` until measured), with
        ``shown_evals`` evaluations finished (those of the current batch included). Here: the
        seconds per evaluation of the last batch, or of the current one while it runs."""
        per_eval = self.eval_rate(shown_evals)
        if per_eval is None:
            return None
        return per_eval * max(0, self.budget - int(shown_evals))

    def eval_rate(self, shown_evals: int) -> float | None:
        """Seconds per real evaluation: of the batch running now once some of it finished
        (``shown_evals`` past :attr:`evals`), else of the last batch."""
        if self._phase is not None and self._phase[0] == "evaluate" and shown_evals > self.evals:
            return (time.perf_counter() - self._phase[3]) / (shown_evals - self.evals)
        return self.costs.get("eval_s")

    # ------------------------------------------------------------------ loop

    @property
    def done(self) -> bool:
        return self.evals >= self.budget

    @property
    def remaining(self) -> int:
        return max(0, self.budget - self.evals)

    def iterate(self, evaluator: Evaluator) -> dict[str, float]:
        """Runs one outer iteration and returns its metrics (step = ``self.itr`` after it)."""
        start = time.perf_counter()
        self.itr += 1
        metrics = self.step(evaluator)
        itr_s = time.perf_counter() - start
        self.elapsed_s += itr_s
        metrics.update(self.metrics())
        metrics["time/itr_s"] = itr_s
        metrics["time/total_s"] = self.elapsed_s
        return metrics

    @abc.abstractmethod
    def step(self, evaluator: Evaluator) -> dict[str, float]:
        """One outer iteration: ask, evaluate, tell. Returns iteration-specific metrics."""

    def metrics(self) -> dict[str, float]:
        """Final-archive metrics (every reported metric is computed on it) and counters."""
        m = archive_metrics(
            self.final_archive, prefix="archive", objective_range=self.domain.objective_range
        )
        m["evals/total"] = self.evals
        m["evals/failed"] = self.failed
        return m

    # ------------------------------------------------------------------ real evaluations

    def evaluate(self, evaluator: Evaluator, solutions: np.ndarray) -> list[ScenarioResult]:
        """Evaluates ``solutions`` for real and inserts successes into the final archive.

        One seed per solution is drawn from the master generator, so results do not depend on
        how the evaluator distributes the batch.
        """
        solutions = np.asarray(solutions, dtype=np.float64)
        n = len(solutions)
        if n == 0:
            return []
        if n > self.remaining:
            raise RuntimeError(f"asked to evaluate {n} scenarios with {self.remaining} left")
        seeds = self.rng.integers(0, 2**31 - 1, size=n)
        self.report_phase("evaluate", 0, n)
        t0 = time.perf_counter()
        results = evaluator.evaluate(solutions, seeds)
        self._last_eval_s = time.perf_counter() - t0
        self.costs["eval_s"] = self._last_eval_s / n
        self._phase = None
        ok = [i for i, r in enumerate(results) if r.ok]
        for i, r in enumerate(results):
            if not r.ok:
                self.failed += 1
                kind = r.reason.split(":")[0]
                self.failure_counts[kind] = self.failure_counts.get(kind, 0) + 1
                self.failures.append(
                    FailureRecord(self.itr, self.evals + i, int(seeds[i]), r.reason,
                                  solutions[i].tolist())
                )
        if ok:
            self.final_archive.add(
                solutions[ok],
                np.array([results[i].objective for i in ok]),
                np.stack([results[i].measures for i in ok]),
                seed=seeds[ok].astype(np.int64),
                search_objective=np.array([results[i].search_objective for i in ok]),
            )
        self.evals += n
        return results

    def batch_metrics(self, results: list[ScenarioResult]) -> dict[str, float]:
        ok = [r for r in results if r.ok]
        m = {
            "evals/batch": float(len(results)),
            "evals/batch_failed": float(len(results) - len(ok)),
            "time/eval_s": self._last_eval_s,
        }
        if ok:
            m["evals/batch_mean_objective"] = float(np.mean([r.objective for r in ok]))
            m["evals/batch_mean_search_objective"] = float(
                np.mean([r.search_objective for r in ok])
            )
        else:
            m["evals/batch_mean_objective"] = math.nan
        return m

    def search_tell_arrays(
        self, results: list[ScenarioResult], n_asked: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Objectives and measures to tell a scheduler for ``n_asked`` asked solutions.

        Successful results get the regularized objective and the search measures; failed and
        budget-truncated solutions get :data:`FAILED_OBJECTIVE` and in-range dummy measures.
        """
        spec = self.domain.search_archive
        objective = np.full(n_asked, FAILED_OBJECTIVE)
        measures = np.tile(np.array([lo for lo, _ in spec.ranges], dtype=np.float64), (n_asked, 1))
        for i, r in enumerate(results):
            if r.ok:
                objective[i] = r.search_objective
                measures[i] = r.search_measures
        return objective, measures
