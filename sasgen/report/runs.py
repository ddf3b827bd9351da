"""Reading experiment runs back from MLflow: finished job runs, their groups, histories, artifacts.

A *job run* is what ``sasgen.run.run`` leaves in MLflow: tags ``algo``, ``domain``, ``seed``,
params = the flattened composed config, metrics per outer iteration. Sweep parents (tag
``sweep=true`` or referenced as ``mlflow.parentRunId``) and report runs (tag
``sasgen.report=true``) are not job runs.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import yaml

from sasgen.algorithms.registry import BUILTINS

__all__ = [
    "BUILTIN_NAMES",
    "REPORT_TAG",
    "Group",
    "Names",
    "RunRecord",
    "client_for",
    "download_artifact",
    "fetch_runs",
    "group_runs",
    "mixed_budget_warnings",
    "metric_history",
]

#: Tag that marks the runs written by the report commands (never read back as job runs).
REPORT_TAG = "sasgen.report"


def client_for(uri: str, *, must_exist: bool = False):
    """An ``MlflowClient`` for ``uri`` (sqlite stores get SQLAlchemy's NullPool).

    Args:
        uri: The tracking URI.
        must_exist: Refuse a sqlite store whose file does not exist (the reading commands:
            report, explorer, replay, surrogate table), instead of creating an empty one and
            then saying that the experiment or run does not exist.

    Raises:
        LookupError: ``must_exist`` and no such sqlite file.
    """
    import warnings

    if must_exist and uri.startswith("sqlite:///") and uri != "sqlite:///:memory:":
        path = Path(uri[len("sqlite:///"):])
        if not path.is_file():
            raise LookupError(
                f"no MLflow store at {path.resolve()} (tracking.uri={uri}); pass the store "
                "the runs were logged to, e.g. tracking.uri=sqlite:////abs/path/mlflow.db")

    warnings.filterwarnings("ignore", message=".*noload.*")
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    if uri.startswith("sqlite:"):
        os.environ.setdefault("MLFLOW_SQLALCHEMYSTORE_POOLCLASS", "NullPool")
    from mlflow.tracking import MlflowClient

    from sasgen.tracking.mlflow_sink import quiet_mlflow_loggers

    quiet_mlflow_loggers()  # no "Create SQLAlchemy engine ..." INFO line on the terminal
    return MlflowClient(tracking_uri=uri)


def _parse_param(text: str) -> Any:
    if text == "None":
        return None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


@dataclasses.dataclass
class RunRecord:
    """One finished job run as the report sees it.

    Attributes:
        run_id: MLflow run id.
        experiment_id: Its MLflow experiment.
        name: Run name.
        algo: ``algo`` tag.
        domain: ``domain`` tag.
        seed: ``seed`` tag.
        params: Raw MLflow params (strings).
        metrics: Final (last-step) value of every metric.
        tags: All tags.
        label: Group label (the algorithm, plus any ``group_by`` params).
    """

    run_id: str
    experiment_id: str
    name: str
    algo: str
    domain: str
    seed: int
    params: dict[str, str]
    metrics: dict[str, float]
    tags: dict[str, str]
    label: str = ""

    def param(self, key: str, default: Any = None) -> Any:
        """A param parsed back to its YAML value (``"[25, 100]"`` -> ``[25, 100]``)."""
        if key not in self.params:
            return default
        return _parse_param(self.params[key])

    @property
    def cells(self) -> int:
        """Cells of the final archive (product of ``domain.final_archive.dims``)."""
        dims = self.param("domain.final_archive.dims")
        if not dims:
            raise KeyError(f"run {self.run_id} has no param domain.final_archive.dims")
        return int(np.prod([int(d) for d in dims]))

    @property
    def objective_range(self) -> tuple[float, float]:
        """The domain's objective range, as the run logged it (``facts.objective_range``;
        ``domain.objective_range`` in runs of before the domains were plugins)."""
        value = self.param("facts.objective_range") or self.param("domain.objective_range")
        if not value:
            raise KeyError(f"run {self.run_id} logged no objective range (facts.objective_range)")
        lo, hi = value
        return float(lo), float(hi)

    def final(self, key: str) -> float:
        """Final value of a metric (nan when never logged)."""
        return float(self.metrics.get(key, math.nan))

    @property
    def budget(self) -> int | None:
        """The run's evaluation budget: its ``budget`` param, else its final ``evals/total``
        (None when it has neither)."""
        value = self.param("budget")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return int(value)
        evals = self.final("evals/total")
        return int(round(evals)) if math.isfinite(evals) else None


@dataclasses.dataclass
class Group:
    """The runs of one algorithm (label) in one domain, sorted by seed.

    Attributes:
        domain: The domain.
        label: Group label: the algorithm, any ``group_by`` params and, when the report holds
            several budgets, the budget.
        algo: The algorithm.
        runs: The runs.
        budget: The budget every run shares (None: unknown, or several budgets pooled on
            request; :attr:`budgets` lists them).
    """

    domain: str
    label: str
    algo: str
    runs: list[RunRecord]
    budget: int | None = None

    @property
    def seeds(self) -> list[int]:
        return [r.seed for r in self.runs]

    @property
    def budgets(self) -> list[int | None]:
        """The distinct budgets of the runs (sorted, unknown last)."""
        return sorted({r.budget for r in self.runs}, key=_budget_key)

    def values(self, key: str) -> np.ndarray:
        """Final values of a metric over the runs (seed order)."""
        return np.array([r.final(key) for r in self.runs], dtype=np.float64)


def _experiment_ids(client, names: Sequence[str]) -> dict[str, str]:
    ids = {}
    for name in names:
        exp = client.get_experiment_by_name(name)
        if exp is None:
            known = sorted(e.name for e in client.search_experiments())
            raise LookupError(f"no MLflow experiment named {name!r} (known: {known})")
        ids[name] = exp.experiment_id
    return ids


def _search_all(client, experiment_ids: list[str], filter_string: str = "") -> list:
    runs, token = [], None
    while True:
        page = client.search_runs(experiment_ids, filter_string=filter_string,
                                  max_results=1000, page_token=token)
        runs.extend(page)
        token = page.token
        if not token:
            return runs


def _label(algo: str, params: dict[str, str], group_by: Sequence[str]) -> str:
    if not group_by:
        return algo
    extra = ", ".join(f"{k.split('.')[-1]}={params.get(k, '?')}" for k in group_by)
    return f"{algo} ({extra})"


def fetch_runs(
    client,
    experiments: Sequence[str],
    *,
    domains: Sequence[str] = (),
    algos: Sequence[str] = (),
    group_by: Sequence[str] = (),
) -> list[RunRecord]:
    """The FINISHED job runs of the experiments (no sweep parents, no report runs).

    Args:
        client: An ``MlflowClient``.
        experiments: Experiment names.
        domains: Keep only these domains (empty: all).
        algos: Keep only these algorithms (empty: all).
        group_by: Params appended to each run's group label.

    Raises:
        LookupError: When an experiment does not exist.
    """
    ids = list(_experiment_ids(client, experiments).values())
    every = _search_all(client, ids)
    parents = {r.data.tags.get("mlflow.parentRunId") for r in every} - {None}
    out: list[RunRecord] = []
    for r in every:
        tags = r.data.tags
        if r.info.status != "FINISHED" or r.info.run_id in parents:
            continue
        if tags.get("sweep") == "true" or tags.get(REPORT_TAG) == "true":
            continue
        algo, domain = tags.get("algo"), tags.get("domain")
        if not algo or not domain:
            continue
        if (domains and domain not in domains) or (algos and algo not in algos):
            continue
        seed = tags.get("seed", r.data.params.get("seed", "0"))
        out.append(RunRecord(
            run_id=r.info.run_id, experiment_id=r.info.experiment_id,
            name=r.info.run_name or "", algo=algo, domain=domain, seed=int(seed),
            params=dict(r.data.params), metrics=dict(r.data.metrics), tags=dict(tags),
            label=_label(algo, r.data.params, group_by),
        ))
    return out


@dataclasses.dataclass(frozen=True)
class Names:
    """How one report names and orders its algorithms and domains, read from its own runs
    (:meth:`of`), so that nothing one report reads carries over to the next.

    The built-in algorithms keep the labels and the order of
    :data:`~sasgen.algorithms.registry.BUILTINS`; an algorithm from outside the package is
    named and ranked by what its runs logged: ``facts.algo_label`` and ``facts.algo_rank``,
    its class's ``label`` and ``report_rank`` (:func:`sasgen.run.algorithm_facts`). Ranked ones
    follow the built-ins by rank, the others alphabetically; an algorithm without a label is
    shown by its name. A domain is titled by its runs' ``domain.label`` (its name where they
    logged none).

    Attributes:
        algo_labels: Label per algorithm from outside the package.
        algo_ranks: Rank per algorithm from outside the package.
        domain_labels: Title per domain.
    """

    algo_labels: Mapping[str, str] = dataclasses.field(default_factory=dict)
    algo_ranks: Mapping[str, float] = dataclasses.field(default_factory=dict)
    domain_labels: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("algo_labels", "algo_ranks", "domain_labels"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    @classmethod
    def of(cls, runs: Iterable[RunRecord]) -> Names:
        """The names the runs logged (where runs disagree, the last one read wins)."""
        builtin = {b.name for b in BUILTINS}
        labels: dict[str, str] = {}
        ranks: dict[str, float] = {}
        domains: dict[str, str] = {}
        for r in runs:
            if r.params.get("domain.label"):
                domains[r.domain] = r.params["domain.label"]
            if r.algo in builtin:
                continue
            if r.params.get("facts.algo_label"):
                labels[r.algo] = r.params["facts.algo_label"]
            rank = r.param("facts.algo_rank")
            if isinstance(rank, (int, float)) and not isinstance(rank, bool) \
                    and math.isfinite(rank):
                ranks[r.algo] = float(rank)
        return cls(algo_labels=labels, algo_ranks=ranks, domain_labels=domains)

    def algo(self, algo: str) -> str:
        """Display name of an algorithm (``cma_mae`` -> ``CMA-MAE``)."""
        return _BUILTIN_LABELS.get(algo) or self.algo_labels.get(algo, algo)

    def label(self, label: str) -> str:
        """Display name of a group label (``cma_mae (reg_coeff=0.0)`` ->
        ``CMA-MAE (reg_coeff=0.0)``)."""
        algo, _, rest = label.partition(" ")
        return f"{self.algo(algo)} {rest}".strip()

    def domain(self, domain: str) -> str:
        """Title of a domain."""
        return self.domain_labels.get(domain, domain)

    def order(self) -> tuple[str, ...]:
        """The preferred order of the algorithms: the built-ins, then those from outside with
        a rank, by rank (the rest follow alphabetically, :func:`group_runs`)."""
        ranked = sorted((a for a in self.algo_ranks if a not in _BUILTIN_LABELS),
                        key=lambda a: (self.algo_ranks[a], a))
        return (*_BUILTIN_LABELS, *ranked)


#: The built-in algorithms' labels, in their order.
_BUILTIN_LABELS = {b.name: b.label for b in BUILTINS}
#: The names of a report that read no run: the built-in algorithms' labels only.
BUILTIN_NAMES = Names()


def _order(values: Iterable[str], preferred: Sequence[str], explicit: Sequence[str]) -> list[str]:
    values = set(values)
    if explicit:
        return [v for v in explicit if v in values]
    first = [v for v in preferred if v in values]
    return first + sorted(values - set(first))


def _budget_key(budget: int | None) -> tuple[int, int]:
    return (1, 0) if budget is None else (0, int(budget))


def _with_budget(label: str, budget: int | None) -> str:
    """``cma_mae`` -> ``cma_mae (budget=300)``; ``cma_mae (reg_coeff=0.0)`` ->
    ``cma_mae (reg_coeff=0.0, budget=300)``; a label that names its budget already
    (``group_by=[budget]``) stays as it is."""
    if "budget=" in label:
        return label
    text = f"budget={'?' if budget is None else budget}"
    if label.endswith(")") and " (" in label:
        return f"{label[:-1]}, {text})"
    return f"{label} ({text})"


def _run_list(runs: Sequence[RunRecord]) -> str:
    return ", ".join(f"{r.run_id[:8]} (seed {r.seed})" for r in runs)


def mixed_budget_warnings(runs: Sequence[RunRecord], *, pooled: bool = False) -> list[str]:
    """One warning per (domain, label) whose runs have different budgets, naming the runs.

    Args:
        runs: Job runs.
        pooled: Whether the report pools those budgets into one group (``pool_budgets=true``)
            or reports them separately (the default).
    """
    out = []
    keys = dict.fromkeys((r.domain, r.label) for r in runs)
    for domain, label in keys:
        members = [r for r in runs if (r.domain, r.label) == (domain, label)]
        budgets = sorted({r.budget for r in members}, key=_budget_key)
        if len(budgets) < 2:
            continue
        parts = "; ".join(
            f"budget {b if b is not None else 'unknown'}: "
            f"{_run_list(sorted((r for r in members if r.budget == b), key=lambda r: r.seed))}"
            for b in budgets)
        how = ("POOLED into one mean (pool_budgets=true)" if pooled
               else "reported as separate groups")
        out.append(f"{domain}/{label}: runs with different budgets, {how}: {parts}")
    return out


def group_runs(
    runs: Sequence[RunRecord],
    *,
    domains: Sequence[str] = (),
    algos: Sequence[str] = (),
    split_budgets: bool = True,
    domain_order: Sequence[str] = (),
    names: Names | None = None,
) -> list[Group]:
    """Groups runs by (domain, label, budget), in the paper's algorithm order and the given
    domain order.

    Runs of different budgets are never averaged together unless ``split_budgets=False``.
    When the runs hold more than one budget, every label carries its budget
    (``cma_mae (budget=300)``) so that tables, curves and heatmaps keep the groups apart.

    Args:
        runs: Job runs.
        domains: Explicit domain order and filter (default: all).
        domain_order: Preferred order of the domains present (then alphabetical).
        algos: Explicit algorithm order (default: :meth:`Names.order`, then alphabetical).
        split_budgets: False: pool the budgets of a (domain, label) into one group (see
            :func:`mixed_budget_warnings` for the warning that must go with it).
        names: The report's names (default: :meth:`Names.of` the runs).
    """
    preferred = (names or Names.of(runs)).order()
    several = split_budgets and len({r.budget for r in runs}) > 1
    groups: list[Group] = []
    for domain in _order((r.domain for r in runs), domain_order, domains):
        in_domain = [r for r in runs if r.domain == domain]
        for algo in _order((r.algo for r in in_domain), preferred, algos):
            labels = sorted({r.label for r in in_domain if r.algo == algo})
            for label in labels:
                members = [r for r in in_domain if r.label == label]
                budgets = sorted({r.budget for r in members}, key=_budget_key)
                parts = ([(b, [r for r in members if r.budget == b]) for b in budgets]
                         if split_budgets else [(budgets[0] if len(budgets) == 1 else None,
                                                 members)])
                for budget, part in parts:
                    part = sorted(part, key=lambda r: (r.seed, r.run_id))
                    groups.append(Group(domain=domain,
                                        label=_with_budget(label, budget) if several else label,
                                        algo=algo, runs=part, budget=budget))
    return groups


def metric_history(client, run_id: str, key: str) -> dict[int, float]:
    """``{step: value}`` of one metric (the last value logged at a step wins)."""
    hist = sorted(client.get_metric_history(run_id, key), key=lambda m: (m.step, m.timestamp))
    return {int(m.step): float(m.value) for m in hist}


def download_artifact(client, run_id: str, path: str, dst: str | os.PathLike | None = None) -> Path:
    """Downloads one artifact of a run and returns its local path.

    Args:
        client: An ``MlflowClient``.
        run_id: The run.
        path: Artifact path, e.g. ``archive/final_archive.parquet``.
        dst: Local folder (default: a new temporary folder).

    Raises:
        FileNotFoundError: When the run has no such artifact.
    """
    dst = Path(dst) if dst is not None else Path(tempfile.mkdtemp(prefix="sasgen-report-"))
    dst.mkdir(parents=True, exist_ok=True)
    try:
        local = client.download_artifacts(run_id, path, str(dst))
    except Exception as exc:  # noqa: BLE001 - MLflow raises several types for a missing file
        raise FileNotFoundError(f"run {run_id} has no artifact {path!r}: {exc}") from exc
    local = Path(local)
    if not local.exists():
        raise FileNotFoundError(f"run {run_id} has no artifact {path!r}")
    return local
