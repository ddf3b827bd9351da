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
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "ALGO_LABELS",
    "ALGO_ORDER",
    "ALGO_RANKS",
    "DOMAIN_LABELS",
    "REPORT_TAG",
    "Group",
    "RunRecord",
    "algo_order",
    "client_for",
    "download_artifact",
    "fetch_runs",
    "group_runs",
    "mixed_budget_warnings",
    "metric_history",
]

#: Tag that marks the runs written by the report commands (never read back as job runs).
REPORT_TAG = "sasgen.report"

#: The built-in algorithms in the paper's order, and their labels: the classes' own
#: ``report_rank`` and ``label`` (sasgen/algorithms/; tests/algorithms/test_registry.py checks
#: that they agree), kept here so that a report needs no algorithm code.
ALGO_ORDER = ("dsas", "sas", "cma_mae", "map_elites", "random")
ALGO_LABELS = {"dsas": "DSAS", "sas": "SAS", "cma_mae": "CMA-MAE", "map_elites": "MAP-Elites",
               "random": "Random Search"}
#: Ranks of the algorithms from outside the package in the runs read so far: each run's
#: ``facts.algo_rank`` param (its class's ``report_rank``); their labels, its
#: ``facts.algo_label`` (the class's ``label``), join :data:`ALGO_LABELS`. Ranked ones follow
#: the built-ins by rank, the others alphabetically.
ALGO_RANKS: dict[str, float] = {}
#: Titles of the domains of the runs read so far: each run's ``domain.label`` param (a domain's
#: title is the domain's own fact; reports show the name where a run logged none).
DOMAIN_LABELS: dict[str, str] = {}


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
        if r.data.params.get("domain.label"):
            DOMAIN_LABELS[domain] = r.data.params["domain.label"]
        _note_algorithm(algo, r.data.params)
        out.append(RunRecord(
            run_id=r.info.run_id, experiment_id=r.info.experiment_id,
            name=r.info.run_name or "", algo=algo, domain=domain, seed=int(seed),
            params=dict(r.data.params), metrics=dict(r.data.metrics), tags=dict(tags),
            label=_label(algo, r.data.params, group_by),
        ))
    return out


def _note_algorithm(algo: str, params: dict[str, str]) -> None:
    """Records the label and the rank an algorithm from outside the package logged."""
    if algo in ALGO_ORDER:
        return
    if params.get("facts.algo_label"):
        ALGO_LABELS[algo] = params["facts.algo_label"]
    rank = _parse_param(params["facts.algo_rank"]) if "facts.algo_rank" in params else None
    if isinstance(rank, (int, float)) and math.isfinite(rank):
        ALGO_RANKS[algo] = float(rank)


def algo_order() -> tuple[str, ...]:
    """The preferred order of the algorithms: the built-ins (:data:`ALGO_ORDER`), then those
    from outside with a rank (:data:`ALGO_RANKS`), by rank; the rest follow alphabetically."""
    ranked = sorted((a for a in ALGO_RANKS if a not in ALGO_ORDER),
                    key=lambda a: (ALGO_RANKS[a], a))
    return (*ALGO_ORDER, *ranked)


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
        algos: Explicit algorithm order (default: :func:`algo_order`, then alphabetical).
        split_budgets: False: pool the budgets of a (domain, label) into one group (see
            :func:`mixed_budget_warnings` for the warning that must go with it).
    """
    several = split_budgets and len({r.budget for r in runs}) > 1
    groups: list[Group] = []
    for domain in _order((r.domain for r in runs), domain_order, domains):
        in_domain = [r for r in runs if r.domain == domain]
        for algo in _order((r.algo for r in in_domain), algo_order(), algos):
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
