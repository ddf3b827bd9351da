"""The domain interface shared by every HRI scenario domain.

A *domain* turns a raw QD solution (scenario parameters θ, paper Sec. 3) into a simulated
human-robot interaction and reports what the search needs: the objective, the measures of the
final (ground-truth) archive, the measures of the search (training) archive, the regularization
cost of the pre-processing (clip or MIQP repair, paper App. C), the occupancy grids that the
surrogate learns (App. B) and a success/failure status.

Domains are plain, picklable objects built from a :class:`~sasgen.config.DomainConfig`; any
simulator state (PyBullet clients, loaded URDFs) is created lazily per process and never pickled,
so the same object can be shipped to Dask workers (`docs/libraries.md` §6).
"""

from __future__ import annotations

import abc
import dataclasses
import math
import traceback
from typing import Any

import numpy as np

__all__ = ["ArchiveSpec", "ScenarioResult", "Domain", "ScenarioError"]


class ScenarioError(RuntimeError):
    """A scenario that cannot be generated or simulated (e.g. MDP value iteration diverges).

    Raised inside :meth:`Domain.simulate`; :meth:`Domain.evaluate` turns it into a failed
    :class:`ScenarioResult` with the message as its reason.
    """


@dataclasses.dataclass(frozen=True)
class ArchiveSpec:
    """Grid archive layout (pyribs ``GridArchive`` dims / ranges / CMA-MAE settings).

    Attributes:
        dims: Cells per measure.
        ranges: ``(low, high)`` per measure.
        learning_rate: CMA-MAE threshold learning rate α; ``None`` = plain elitist archive.
        threshold_min: Initial threshold of every cell (``-inf`` for plain archives).
    """

    dims: tuple[int, ...]
    ranges: tuple[tuple[float, float], ...]
    learning_rate: float | None = None
    threshold_min: float = -math.inf

    @classmethod
    def from_config(cls, cfg: Any) -> ArchiveSpec:
        """From an ``ArchiveConfig`` node (``learning_rate: null`` = plain, ``threshold_min:
        null`` = -inf)."""
        lr, tmin = cfg.learning_rate, cfg.threshold_min
        return cls(
            dims=tuple(int(d) for d in cfg.dims),
            ranges=tuple((float(lo), float(hi)) for lo, hi in cfg.ranges),
            learning_rate=None if lr is None else float(lr),
            threshold_min=-math.inf if tmin is None else float(tmin),
        )

    @property
    def measure_dim(self) -> int:
        return len(self.dims)

    @property
    def cells(self) -> int:
        return int(np.prod(self.dims))


@dataclasses.dataclass
class ScenarioResult:
    """Outcome of simulating one scenario.

    Attributes:
        ok: False when the scenario failed (exception, non-finite output, infeasible repair,
            timeout). A failed result is counted and logged but never inserted in an archive.
        reason: Why it failed ("" when ok).
        objective: Raw objective for the final archive (e.g. time in seconds; ``100 - T`` for
            the high-team-performance variant, App. I).
        search_objective: Objective for the search (training) archive:
            ``objective - reg_coeff * reg_cost`` (`docs/algorithms.md` §6.1, §7).
        measures: Final-archive measures, shape ``(final_measure_dim,)``.
        search_measures: Search-archive measures, shape ``(search_measure_dim,)`` (the final
            measures plus, for collaboration, the three "which region" measures, App. D.2).
        reg_cost: Regularization cost of the pre-processing (clip violation or MIQP cost).
        occupancy: Occupancy grids ``(channels, 32, 32)``, each channel sums to 1 (App. B).
        scenario: The solution actually simulated (after clipping / repair).
        info: Domain-specific scalars (wait times, repair status and time, replans, ...).
        trajectories: Per-tick records (only when ``record=True``): arrays keyed by name,
            e.g. ``"t"``, ``"robot_ee"`` (T, 3), ``"human"`` (T, 3); plus ``"goals"``.
    """

    ok: bool
    reason: str = ""
    objective: float = math.nan
    search_objective: float = math.nan
    measures: np.ndarray | None = None
    search_measures: np.ndarray | None = None
    reg_cost: float = 0.0
    occupancy: np.ndarray | None = None
    scenario: np.ndarray | None = None
    info: dict[str, Any] = dataclasses.field(default_factory=dict)
    trajectories: dict[str, np.ndarray] | None = None

    @classmethod
    def failure(cls, reason: str, **kwargs: Any) -> ScenarioResult:
        return cls(ok=False, reason=reason, **kwargs)

    def check_finite(self) -> ScenarioResult:
        """Returns self, or a failure if any reported number is not finite."""
        if not self.ok:
            return self
        values = [self.objective, self.search_objective, self.reg_cost]
        arrays = [self.measures, self.search_measures]
        if not all(math.isfinite(v) for v in values) or not all(
            a is not None and np.all(np.isfinite(a)) for a in arrays
        ):
            return ScenarioResult.failure(
                "non-finite objective or measures "
                f"(objective={self.objective}, measures={self.measures})",
                scenario=self.scenario,
                info=self.info,
            )
        return self


class Domain(abc.ABC):
    """Base class of the scenario domains (teleoperation, collaboration).

    Subclasses define the attributes below in ``__init__`` and implement :meth:`simulate`,
    :meth:`sample_uniform` and the surrogate-side helpers.

    Attributes:
        name: Config name (``teleop``, ``collab1``, ...).
        solution_dim: Length of a raw solution θ.
        x0: Emitter start point (CMA-MAE, SAS, DSAS), shape ``(solution_dim,)``.
        sigma0: Initial step size of the CMA-ES based emitters.
        objective_norm: N, the surrogate learns ``search_objective / N`` (`docs/surrogate.md` §2.2).
        objective_range: ``(min, max)`` of the raw objective (for the normalized QD-score).
        final_archive: Layout of the final (ground-truth) archive.
        search_archive: Layout of the search (training / surrogate) archive.
        downsample_dims: Downsample archive dims (surrogate algorithms, `docs/algorithms.md` §4.4).
        occupancy_channels: Number of occupancy grids (1 teleop, 2 collaboration).
        measure_names: Names of the final-archive measures.
    """

    name: str
    solution_dim: int
    x0: np.ndarray
    sigma0: float
    objective_norm: float
    objective_range: tuple[float, float]
    final_archive: ArchiveSpec
    search_archive: ArchiveSpec
    downsample_dims: tuple[int, ...]
    occupancy_channels: int
    measure_names: tuple[str, ...]

    def _init_common(self, cfg: Any) -> None:
        """Sets the attributes every domain reads from its ``DomainConfig``."""
        self.name = str(cfg.name)
        self.solution_dim = int(cfg.solution_dim)
        self.x0 = np.asarray(cfg.x0, dtype=np.float64)
        self.sigma0 = float(cfg.sigma0)
        self.objective_norm = float(cfg.objective_norm)
        lo, hi = cfg.objective_range
        self.objective_range = (float(lo), float(hi))
        self.final_archive = ArchiveSpec.from_config(cfg.final_archive)
        self.search_archive = ArchiveSpec.from_config(cfg.search_archive)
        self.downsample_dims = tuple(int(d) for d in cfg.downsample_dims)
        self.occupancy_channels = int(cfg.occupancy_channels)
        self.reg_coeff = float(cfg.reg_coeff)

    # ------------------------------------------------------------------ real evaluations

    @abc.abstractmethod
    def simulate(self, solution: np.ndarray, *, seed: int, record: bool = False) -> ScenarioResult:
        """Pre-processes (clip / repair) and simulates one scenario.

        May raise :class:`ScenarioError` (or anything else) for a failed scenario; callers use
        :meth:`evaluate`, which never raises for scenario-level problems.

        Args:
            solution: Raw solution, shape ``(solution_dim,)``.
            seed: Per-scenario seed (only the stochastic human uses it).
            record: Also return per-tick trajectories for replay and rendering.
        """

    def evaluate(self, solution: np.ndarray, *, seed: int, record: bool = False) -> ScenarioResult:
        """Like :meth:`simulate`, but every failure becomes a failed :class:`ScenarioResult`."""
        solution = np.asarray(solution, dtype=np.float64)
        if solution.shape != (self.solution_dim,):
            raise ValueError(
                f"{self.name}: solution must have shape ({self.solution_dim},), "
                f"got {solution.shape}"
            )
        if not np.all(np.isfinite(solution)):
            return ScenarioResult.failure("non-finite solution", scenario=solution)
        try:
            result = self.simulate(solution, seed=seed, record=record)
        except ScenarioError as exc:
            return ScenarioResult.failure(f"scenario error: {exc}", scenario=solution)
        except Exception as exc:  # noqa: BLE001 - a crashed simulation is a counted failure
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            return ScenarioResult.failure(f"simulation crashed: {tb}", scenario=solution)
        return result.check_finite()

    @abc.abstractmethod
    def sample_uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Uniform samples over the nominal scenario space, shape ``(n, solution_dim)``.

        Used by random search and for the initial surrogate dataset (`docs/algorithms.md` §3.6, §4).
        """

    # ------------------------------------------------------------------ surrogate side

    def surrogate_input(self, solutions):
        """Model input for a batch of raw solutions (torch or numpy, ``(B, solution_dim)``).

        Collaboration zeroes the dead entries 0, 3, 6 (`docs/algorithms.md` §5); the default is identity.
        """
        return solutions

    @abc.abstractmethod
    def surrogate_regularization(self, solutions):
        """Analytic inner-loop penalty reg(θ) (`docs/algorithms.md` §7), differentiable in torch.

        Args:
            solutions: ``torch.Tensor`` of shape ``(B, solution_dim)``.

        Returns:
            ``torch.Tensor`` of shape ``(B,)``.
        """

    def surrogate_extra_measures(self, solutions):
        """Extra search-archive measures computed analytically from raw solutions.

        Args:
            solutions: ``torch.Tensor`` of shape ``(B, solution_dim)``.

        Returns:
            ``torch.Tensor`` of shape ``(B, search_measure_dim - final_measure_dim)``
            (zero columns by default).
        """
        return solutions[:, :0]
