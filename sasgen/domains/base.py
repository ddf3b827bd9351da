"""The domain interface shared by every HRI scenario domain.

A *domain* turns a raw QD solution (scenario parameters θ, paper Sec. 3) into a simulated
human-robot interaction and reports what the search needs: the objective, the measures of the
final (ground-truth) archive, the measures of the search (training) archive, the regularization
cost of the pre-processing (clip or MIQP repair, paper App. C), the occupancy grids that the
surrogate learns (App. B) and a success/failure status.

A domain is a plugin (`docs/extending.md`): ``conf/domain/<name>.yaml`` names its class in
``_target_``, next to its settings, and the class declares the schema of those settings
(:attr:`Domain.settings_schema`, a subclass of :class:`DomainSettings`) and every fact the
framework needs: θ (:attr:`Domain.theta`), the measures and archives, the objective
(:attr:`Domain.objective`), the occupancy grids it records for the surrogate, how an episode
ended (:meth:`Domain.outcome`) and, optionally, how to draw one (:meth:`Domain.draw_topdown`,
:meth:`Domain.animate`). Nothing outside a domain's own module names a domain.

Domains are plain, picklable objects; any simulator state (PyBullet clients, loaded URDFs) is
created lazily per process and never pickled, so the same object can be shipped to Dask workers
(`docs/libraries.md` §6).
"""

from __future__ import annotations

import abc
import dataclasses
import math
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, List, Optional

import numpy as np
from omegaconf import MISSING

from sasgen.config.errors import ConfigError, require
from sasgen.config.schemas import ArchiveConfig, MapElitesConfig
from sasgen.domains.scale import ThetaScale, ThetaScaleRule

__all__ = ["ArchiveSpec", "Domain", "DomainSettings", "EpisodeOutcome", "Measure", "Objective",
           "Parameter", "ScenarioError", "ScenarioResult"]


@dataclasses.dataclass
class DomainSettings:
    """What every domain's config holds: its class, name and the domain-dependent search settings.

    A domain's own schema subclasses this with its simulation settings
    (:attr:`Domain.settings_schema`); ``conf/domain/<name>.yaml`` gives the values.

    Attributes:
        _target_: Dotted path of the :class:`Domain` subclass (Hydra's convention).
        name: Config name (``conf/domain/<name>.yaml``).
        label: Title in reports and the explorer (default: the name).
        x0: Emitter start point of CMA-MAE, SAS and DSAS (θ-sized).
        sigma0: Initial step size of the CMA-ES based emitters, in the search coordinates of
            ``theta_scale``.
        theta_scale: The coordinates the CMA-ES based emitters search θ in: ``none``, θ
            itself; ``range``, each entry in units of its nominal range, so that one
            ``sigma0`` is a share of every range (:mod:`sasgen.domains.scale`).
        map_elites: MAP-Elites' start point, mutation sigma and batch size.
        final_archive: Layout of the final (ground-truth) archive (one dim per measure).
        search_archive: Layout of the search archive (CMA-MAE settings; the final measures
            first, then any extra search measures).
        downsample_dims: Downsample archive of the surrogate algorithms (`docs/algorithms.md` §4.4).
        objective_norm: N, the surrogate learns ``search_objective / N`` (`docs/surrogate.md` §2.2).
        reg_coeff: Weight of the pre-processing cost in the search objective.

    Every search setting but ``final_archive`` may be left out (null): it is then derived from
    the domain's facts (:meth:`Domain.derive_search_settings`, `docs/extending.md` §3). The
    paper's domains give every one.
    """

    _target_: str = MISSING
    name: str = MISSING
    label: str | None = None
    x0: Optional[List[float]] = None
    sigma0: Optional[float] = None
    theta_scale: ThetaScaleRule = ThetaScaleRule.none
    map_elites: MapElitesConfig = dataclasses.field(default_factory=MapElitesConfig)
    final_archive: ArchiveConfig = dataclasses.field(default_factory=ArchiveConfig)
    search_archive: Optional[ArchiveConfig] = None
    downsample_dims: Optional[List[int]] = None
    objective_norm: Optional[float] = None
    reg_coeff: float = 1.0


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One entry of θ.

    Attributes:
        name: What it sets, e.g. ``G1 (user goal) x``.
        lower: Low end of the nominal range (random search samples in it).
        upper: High end of the nominal range.
        unit: Its unit (``m``, ``s``, or ``""``).
        used: False for an entry the simulation ignores (left out of the explorer's table).
    """

    name: str
    lower: float
    upper: float
    unit: str = ""
    used: bool = True


@dataclasses.dataclass(frozen=True)
class Measure:
    """One measure of the final archive (its cells and range are the archive's).

    Attributes:
        name: Identifier, e.g. ``goal_distance`` (archive columns, metrics, axes).
        unit: Its unit (``m``, ``s``, or ``""``).
        label: Axis text (default: the name with spaces).
    """

    name: str
    unit: str = ""
    label: str | None = None

    @property
    def axis_label(self) -> str:
        text = self.label or self.name.replace("_", " ")
        return f"{text} ({self.unit})" if self.unit else text


@dataclasses.dataclass(frozen=True)
class Objective:
    """What the objective measures.

    Attributes:
        name: What it is, e.g. ``time to reach the user's goal``.
        unit: Its unit.
        range: ``(min, max)`` of the raw objective (the normalized QD-score, colour bars).
        max_time: The episode's time limit in seconds, where there is one.
        label: Colour-bar and axis text with the unit, e.g.
            ``time to reach the goal (s; 10 = never reached)``.
        meaning: One sentence for the explorer: what a high value means.
    """

    name: str
    unit: str
    range: tuple[float, float]
    max_time: float | None = None
    label: str | None = None
    meaning: str = ""

    @property
    def axis_label(self) -> str:
        if self.label:
            return self.label
        return f"{self.name} ({self.unit})" if self.unit else self.name


@dataclasses.dataclass
class EpisodeOutcome:
    """How an episode ended.

    Attributes:
        status: A short code, e.g. ``reached_goal``, ``completed``, ``timed_out`` or ``failed``
            (the simulation did not run to the end).
        time: Episode time in seconds (nan when it failed or the domain has no time).
        max_time: The episode cap in seconds (nan where there is none).
        text: One line for titles, e.g. ``reached the goal at 4.35 s``.
        details: More lines for the explorer (replans, waits, ...), headline excluded.
    """

    status: str
    time: float
    max_time: float
    text: str
    details: tuple[str, ...] = ()


def failed_outcome(result: Any, max_time: float | None = None) -> EpisodeOutcome:
    """The outcome of a scenario whose simulation failed."""
    reason = getattr(result, "reason", "") or "unknown"
    cap = math.nan if max_time is None else float(max_time)
    return EpisodeOutcome("failed", math.nan, cap, f"simulation failed ({reason})")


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
    """Base class of the scenario domains: the one interface the framework reads a domain by.

    A subclass sets :attr:`settings_schema` and, in ``__init__(self, *, cfg)``, calls
    :meth:`_init_common` and sets the facts below; it implements :meth:`simulate` and
    :meth:`surrogate_regularization`, and may override :meth:`sample_uniform`,
    :meth:`outcome`, :meth:`draw_topdown` and :meth:`animate` (`docs/extending.md`).

    Attributes:
        settings_schema: The dataclass that types this domain's config (a
            :class:`DomainSettings` subclass).
        settings: The typed settings the domain was built from.
        name: Config name (``conf/domain/<name>.yaml``).
        label: Title in reports.
        theta: The entries of θ: names, units and nominal bounds.
        measures: The final-archive measures (names and units).
        search_measure_names: The search-archive measures: the final ones first, then any
            extras computed analytically from θ (:meth:`surrogate_extra_measures`).
        objective: What the objective is: name, unit, range, time limit.
        occupancy_names: The occupancy grids a scenario records for the surrogate, one name per
            channel; empty when the domain records none (then only ``surrogate=mlp`` works).
        x0, sigma0, objective_norm, reg_coeff, final_archive, search_archive,
        downsample_dims: The search settings (:class:`DomainSettings`).
    """

    settings_schema: ClassVar[type[DomainSettings]] = DomainSettings

    @classmethod
    def upgrade_settings(cls, values: dict) -> dict:
        """The settings of a run recorded by an older sasgen, in today's keys (the default:
        unchanged). A domain that renames, removes or adds a setting overrides it, so an old
        run's config still builds the domain for the report's pictures, the explorer and
        replay: each added key takes the value that reproduces the old behaviour. Called on a
        plain copy before the schema types it (:func:`sasgen.domains.domain_settings`)."""
        return values

    settings: Any
    name: str
    label: str
    theta: tuple[Parameter, ...]
    measures: tuple[Measure, ...]
    search_measure_names: tuple[str, ...]
    objective: Objective
    occupancy_names: tuple[str, ...] = ()
    x0: np.ndarray
    sigma0: float
    objective_norm: float
    reg_coeff: float
    final_archive: ArchiveSpec
    search_archive: ArchiveSpec
    downsample_dims: tuple[int, ...]

    def _init_common(self, cfg: Any) -> None:
        """Sets the search settings every domain has (:class:`DomainSettings`); the ones left
        out stay None until :meth:`derive_search_settings` (``build_domain`` calls it)."""
        self.settings = cfg
        self.name = str(cfg.name)
        self.label = str(cfg.label) if cfg.get("label") else self.name
        self.final_archive = ArchiveSpec.from_config(cfg.final_archive)
        self.reg_coeff = float(cfg.reg_coeff)
        self.derived_settings: tuple[str, ...] = ()
        self._set_search_settings(cfg)

    def _set_search_settings(self, cfg: Any) -> None:
        self.x0 = None if cfg.x0 is None else np.asarray(cfg.x0, dtype=np.float64)
        self.sigma0 = None if cfg.sigma0 is None else float(cfg.sigma0)
        self.objective_norm = None if cfg.objective_norm is None else float(cfg.objective_norm)
        self.search_archive = (None if cfg.search_archive is None
                               else ArchiveSpec.from_config(cfg.search_archive))
        self.downsample_dims = (None if cfg.downsample_dims is None
                                else tuple(int(d) for d in cfg.downsample_dims))

    #: Derived defaults (:meth:`derive_search_settings`): σ shares of each entry's range and
    #: the downsample archive's cells per block.
    DERIVED_SIGMA0_SHARE = 0.1
    DERIVED_ME_SIGMA_SHARE = 0.1
    DERIVED_ME_BATCH = 30
    DERIVED_DOWNSAMPLE = 5

    def derive_search_settings(self) -> tuple[str, ...]:
        """Fills the search settings the config left out (null) from the domain's facts, and
        returns their keys (also :attr:`derived_settings`; the run logs them in one line).

        The rules (`docs/extending.md` §3), each overridden by a value in the YAML:

        * ``x0``: the centre of θ's nominal box (:attr:`theta`'s bounds);
        * ``sigma0``: 0.1 × the narrowest entry's range in the search coordinates (CMA-ES
          takes one step size for all of θ; it adapts per direction from there): under
          ``theta_scale: range`` every range is 1, so 0.1; entries of range 0 do not count;
        * ``map_elites.x0``: ``x0``; ``map_elites.sigma``: 0.1 × each entry's range;
          ``map_elites.batch_size``: 30;
        * ``search_archive``: the final archive's cells and ranges, learning rate 0.1 and
          ``threshold_min`` the objective range's low end (CMA-MAE's soft archive, App. A);
          a domain with extra search measures must give it;
        * ``downsample_dims``: each search-archive dim // 5, at least 1;
        * ``objective_norm``: the largest magnitude of the objective range.

        The paper's domains give every setting, so nothing is derived for them.

        Raises:
            ConfigError: ``search_archive`` left out by a domain whose search measures are
                more than its measures.
        """
        from omegaconf import OmegaConf, open_dict

        s = self.settings
        fill: dict[str, Any] = {}
        lo, hi = self.theta_lower, self.theta_upper
        span = hi - lo
        x0 = s.x0 if s.x0 is not None else ((lo + hi) / 2).tolist()
        if s.x0 is None:
            fill["x0"] = [float(v) for v in x0]
        if s.sigma0 is None:
            searched = self.theta_scale.to_search(span)
            searched = searched[searched > 0] if np.any(searched > 0) else np.ones(1)
            fill["sigma0"] = float(self.DERIVED_SIGMA0_SHARE * searched.min())
        if s.map_elites.x0 is None:
            fill["map_elites.x0"] = [float(v) for v in x0]
        if s.map_elites.sigma is None:
            fill["map_elites.sigma"] = [float(v) for v in self.DERIVED_ME_SIGMA_SHARE * span]
        if s.map_elites.batch_size is None:
            fill["map_elites.batch_size"] = self.DERIVED_ME_BATCH
        search = s.search_archive
        if search is None:
            require(len(self.search_measure_names) == len(self.measure_names),
                    "domain.search_archive", f"{self.name} has search measures beyond its "
                    f"measures ({', '.join(self.search_measure_names)}): give the search "
                    "archive's dims and ranges")
            search = {"dims": list(s.final_archive.dims), "ranges": [list(r) for r in
                                                                      s.final_archive.ranges],
                      "learning_rate": 0.1, "threshold_min": float(self.objective_range[0])}
            fill["search_archive"] = search
        if s.downsample_dims is None:
            fill["downsample_dims"] = [max(1, int(d) // self.DERIVED_DOWNSAMPLE)
                                       for d in search["dims"]]
        if s.objective_norm is None:
            norm = max(abs(float(v)) for v in self.objective_range)
            fill["objective_norm"] = norm if norm > 0 else 1.0
        if fill:
            s = s.copy()
            with open_dict(s):
                for key, value in fill.items():
                    if key == "search_archive":
                        value = OmegaConf.merge(OmegaConf.structured(ArchiveConfig), value)
                    OmegaConf.update(s, key, value, merge=False)
            self.settings = s
            self._set_search_settings(s)
        self.derived_settings = tuple(fill)
        return self.derived_settings

    # ------------------------------------------------------------------ derived facts

    @property
    def solution_dim(self) -> int:
        """Length of a raw solution θ."""
        return len(self.theta)

    @property
    def theta_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.theta)

    @property
    def theta_lower(self) -> np.ndarray:
        return np.array([p.lower for p in self.theta], dtype=np.float64)

    @property
    def theta_upper(self) -> np.ndarray:
        return np.array([p.upper for p in self.theta], dtype=np.float64)

    @property
    def theta_scale(self) -> ThetaScale:
        """The map between θ and the coordinates the CMA-ES based emitters search in
        (``domain.theta_scale``, :mod:`sasgen.domains.scale`).

        Raises:
            ConfigError: ``range`` with bounds that are not finite with lower <= upper.
        """
        rule = self.settings.get("theta_scale") or ThetaScaleRule.none
        try:
            return ThetaScale.from_rule(rule, self.theta_lower, self.theta_upper)
        except ValueError as exc:
            raise ConfigError(f"invalid config: domain.theta_scale: {rule} {exc}") from None

    @property
    def measure_names(self) -> tuple[str, ...]:
        """Names of the final-archive measures."""
        return tuple(m.name for m in self.measures)

    @property
    def objective_range(self) -> tuple[float, float]:
        """``(min, max)`` of the raw objective."""
        return self.objective.range

    @property
    def occupancy_channels(self) -> int:
        """Number of occupancy grids a scenario records (0: none)."""
        return len(self.occupancy_names)

    # ------------------------------------------------------------------ reading results

    def outcome(self, result: ScenarioResult) -> EpisodeOutcome:
        """How a simulated episode ended, as text (titles, the explorer, the replay report).

        The default gives the objective with its unit; domains say more.
        """
        if not getattr(result, "ok", False):
            return failed_outcome(result, self.objective.max_time)
        cap = math.nan if self.objective.max_time is None else float(self.objective.max_time)
        unit = f" {self.objective.unit}" if self.objective.unit else ""
        return EpisodeOutcome("done", math.nan, cap,
                              f"{self.objective.name} {float(result.objective):.3f}{unit}")

    def has_hook(self, name: str) -> bool:
        """Whether this domain implements the optional drawing hook ``name``
        (``draw_topdown`` or ``animate``); without it the report and the explorer show numbers."""
        return getattr(type(self), name) is not getattr(Domain, name)

    def draw_topdown(self, trajectories: Mapping[str, np.ndarray], path: Path, *, title: str,
                     outcome: str) -> Path:
        """Optional hook: draws a recorded episode from above into ``path`` (a PNG).

        Args:
            trajectories: ``ScenarioResult.trajectories`` of a ``record=True`` evaluation.
            path: Where to write the figure.
            title: The figure title (run, cell, objective, measures).
            outcome: :attr:`EpisodeOutcome.text` of the episode.

        Returns:
            The written file.
        """
        raise NotImplementedError(f"{type(self).__name__} has no top-down drawing")

    def animate(self, trajectories: Mapping[str, np.ndarray], path: Path, *, frames: int,
                fps: int, width: int, height: int, trail: int,
                title: str) -> tuple[Path, bool | None]:
        """Optional hook: writes a recorded episode as an animated GIF into ``path``.

        Returns:
            ``(file, complete)``: the GIF, and whether it was drawn from the full per-tick
            record (False: a fallback, e.g. a marker in place of the arm; None: not applicable).
        """
        raise NotImplementedError(f"{type(self).__name__} has no animation")

    # ------------------------------------------------------------------ real evaluations

    def warm_up(self) -> None:
        """Optional hook: one-time work of an evaluation process, before its first scenario.

        Called once per evaluation process (each ``eval=local`` child, each Dask worker, the
        run's own process under ``eval.isolation=none``) right after the domain is built, and
        outside every scenario's time limit: compile a JIT kernel, load a model, run one
        throw-away episode. Keep it deterministic; it must not change later outcomes. An
        exception here fails the evaluation process with a message naming the domain
        (`docs/extending.md` §4.5).
        """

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

    def sample_uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Uniform samples over the nominal scenario space, shape ``(n, solution_dim)``.

        Used by random search and for the initial surrogate dataset (`docs/algorithms.md` §3.6,
        §4). The default draws each θ entry uniformly within its :attr:`Parameter` bounds.
        """
        return rng.uniform(self.theta_lower, self.theta_upper, size=(n, self.solution_dim))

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
