"""MLflow sink: sqlite store (or ``MLFLOW_TRACKING_URI``), params once, metrics with explicit steps.

Runs carry MLflow's standard context tags (``mlflow.source.name``, ``mlflow.source.type``,
``mlflow.user``, ``mlflow.source.git.commit`` / ``.branch`` / ``.repoURL``) from MLflow's own
context providers, and the sink keeps MLflow's and alembic's INFO lines off the terminal.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from typing import Any

from sasgen.tracking.base import Sink

__all__ = ["MlflowSink", "quiet_mlflow_loggers", "ui_address"]

_MAX_PARAM_LEN = 6000
#: Loggers whose INFO lines (store creation, migrations) are noise on a user's terminal.
_NOISY_LOGGERS = ("mlflow", "alembic")


def quiet_mlflow_loggers() -> None:
    """MLflow configures its ``mlflow`` logger at INFO when imported; warnings still show."""
    import logging

    for name in _NOISY_LOGGERS:
        logging.getLogger(name).setLevel(logging.WARNING)


def _context_tags() -> dict[str, str]:
    """MLflow's standard run-context tags (source, user, git) from its context providers.

    The git tags come from the folder of the launched script; when that is not in a git
    checkout (a console script, pytest), from the folder of the sasgen package.
    """
    from mlflow.tracking.context.registry import resolve_tags
    from mlflow.utils import mlflow_tags
    from mlflow.utils.git_utils import get_git_branch, get_git_commit, get_git_repo_url

    tags = dict(resolve_tags())
    if mlflow_tags.MLFLOW_GIT_COMMIT not in tags:
        import sasgen

        where = os.path.dirname(os.path.abspath(sasgen.__file__))
        found = {mlflow_tags.MLFLOW_GIT_COMMIT: get_git_commit(where),
                 mlflow_tags.MLFLOW_GIT_BRANCH: get_git_branch(where),
                 mlflow_tags.MLFLOW_GIT_REPO_URL: get_git_repo_url(where)}
        if found[mlflow_tags.MLFLOW_GIT_COMMIT]:
            tags.update({k: v for k, v in found.items() if v})
    return {k: str(v) for k, v in tags.items()}


def ui_address(uri: str, experiment_id: str, run_id: str | None = None) -> tuple[str | None, str]:
    """How to open a run (or an experiment's runs table) in the MLflow UI.

    Args:
        uri: The tracking URI.
        experiment_id: The experiment.
        run_id: The run; ``None`` gives the experiment's runs table.

    Returns:
        ``(command, url)``: the ``mlflow ui`` command to start (``None`` for a tracking server,
        which serves the UI itself) and the address to open. A relative sqlite path is made
        absolute, so the command works from any folder.
    """
    from urllib.parse import urlparse

    # MLflow 3's UI opens an experiment on its GenAI pages unless told the workflow type.
    page = (f"#/experiments/{experiment_id}/runs/{run_id}" if run_id
            else f"#/experiments/{experiment_id}") + "?workflowType=machine_learning"
    scheme = urlparse(uri).scheme
    if scheme in ("http", "https"):
        return None, f"{uri.rstrip('/')}/{page}"
    if uri.startswith("sqlite:///") and uri != "sqlite:///:memory:":
        uri = "sqlite:///" + os.path.abspath(uri[len("sqlite:///"):] or "mlflow.db")
    return f"mlflow ui --backend-store-uri {uri}", f"http://127.0.0.1:5000/{page}"


def _retry(fn, *args, attempts: int = 8, **kwargs):
    """Calls ``fn``, retrying with backoff while sqlite reports a locked database.

    Parallel sweep jobs share one sqlite file; SQLite serialises writers, and a writer that
    waits past the driver's timeout gets "database is locked". Such calls are retried.
    """
    import random
    import time

    for i in range(attempts):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - mlflow wraps the driver error
            if "locked" not in str(exc).lower() or i == attempts - 1:
                raise
            time.sleep(min(2.0, 0.05 * 2**i) * (1 + random.random()))
    return None


@contextlib.contextmanager
def _sqlite_init_lock(uri: str):
    """Serialises store initialisation across processes for ``sqlite:///`` URIs.

    MLflow creates and migrates a new sqlite store on first use; two processes doing that at
    once corrupt the migration ("duplicate column name"). A file lock beside the database
    makes the first one migrate and the others wait.
    """
    if not uri.startswith("sqlite:///"):
        yield
        return
    import fcntl

    db = uri[len("sqlite:///"):]
    lock_path = (db or "mlflow.db") + ".lock"
    os.makedirs(os.path.dirname(os.path.abspath(lock_path)), exist_ok=True)
    with open(lock_path, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _process_tags() -> dict[str, str]:
    import socket

    return {"sasgen.host": socket.gethostname(), "sasgen.pid": str(os.getpid())}


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _mark_stale_runs(client, experiment: str) -> int:
    """Marks RUNNING runs of ``experiment`` whose process (on this host) is gone as KILLED.

    A run killed with SIGKILL, or by a segfault, cannot close its MLflow run; the next sasgen
    run on the same store closes it (tag ``status=lost``). Runs of other hosts are left alone.
    """
    import socket

    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        return 0
    host, marked = socket.gethostname(), 0
    try:
        running = client.search_runs([exp.experiment_id], "attributes.status = 'RUNNING'",
                                     max_results=200)
    except Exception:  # noqa: BLE001 - best effort
        return 0
    for run in running:
        tags = run.data.tags
        pid = tags.get("sasgen.pid", "")
        if tags.get("sasgen.host") != host or not pid.isdigit() or _pid_alive(int(pid)):
            continue
        try:
            _retry(client.set_tag, run.info.run_id, "status", "lost")
            _retry(client.set_terminated, run.info.run_id, status="KILLED")
            marked += 1
        except Exception:  # noqa: BLE001
            pass
    return marked


def runs_tagged(uri: str, experiment: str, key: str, value: str) -> list[str]:
    """The ids of the active runs of ``experiment`` in the store at ``uri`` whose tag ``key`` is
    ``value`` (none when the store or the experiment does not exist yet)."""
    from mlflow.tracking import MlflowClient

    quiet_mlflow_loggers()
    with _sqlite_init_lock(uri):
        client = MlflowClient(tracking_uri=uri)
        exp = _retry(client.get_experiment_by_name, experiment)
    if exp is None:
        return []
    runs = _retry(client.search_runs, [exp.experiment_id],
                  filter_string=f"tags.`{key}` = '{value}'")
    return [r.info.run_id for r in runs]


class MlflowSink(Sink):
    """Logs to one MLflow run through ``MlflowClient`` (no fluent global state).

    Args:
        uri: Tracking URI (default store: ``sqlite:///mlflow.db`` in the launch directory).
        experiment: Experiment name (created if missing).
        run_name: Display name of a new run.
        run_id: Continue this run (resume) instead of creating one.
        parent_run_id: Nest the new run under this (sweep) run.
        tags: Tags of a new run.
    """

    remote = True

    def __init__(
        self,
        *,
        uri: str,
        experiment: str,
        run_name: str | None = None,
        run_id: str | None = None,
        parent_run_id: str | None = None,
        tags: dict[str, str] | None = None,
    ) -> None:
        warnings.filterwarnings("ignore", message=".*noload.*")
        from mlflow.tracking import MlflowClient

        quiet_mlflow_loggers()
        self.uri = uri
        self.experiment = experiment

        with _sqlite_init_lock(uri):
            self.client = MlflowClient(tracking_uri=uri)
            self.client.search_experiments(max_results=1)  # creates / migrates the store
        self.stale_marked = _mark_stale_runs(self.client, experiment)
        #: The run id a resumed run had, when the store no longer holds it (a new run was made).
        self.replaces: str | None = None
        if run_id is not None:
            try:
                _retry(self.client.get_run, run_id)
            except Exception:  # noqa: BLE001 - MLflow's "not found"
                import logging

                logging.getLogger("sasgen").warning(
                    "tracking.uri: the checkpoint's MLflow run %s is not in %s (store lost, or a "
                    "relative sqlite path opened from another launch directory); logging to a "
                    "new run there, rebuilt from the run's local record", run_id, uri)
                self.replaces = run_id
                tags = {**(tags or {}), "sasgen.replaces_run": run_id}
            else:
                self.run_id = run_id
                self.experiment_id = _retry(self.client.get_run, run_id).info.experiment_id
                _retry(self.client.update_run, run_id, status="RUNNING")
                self.set_tags(_process_tags())
                return
        exp = self.client.get_experiment_by_name(experiment)
        if exp is None:
            try:
                exp_id = self.client.create_experiment(experiment)
            except Exception:  # noqa: BLE001 - a parallel job created it first
                exp = _retry(self.client.get_experiment_by_name, experiment)
                if exp is None:
                    raise
                exp_id = exp.experiment_id
        else:
            exp_id = exp.experiment_id
        all_tags = {**_context_tags(), **_process_tags(), **(tags or {})}
        if parent_run_id:
            all_tags["mlflow.parentRunId"] = parent_run_id
        run = _retry(self.client.create_run, exp_id, run_name=run_name, tags=all_tags)
        self.run_id = run.info.run_id
        self.experiment_id = exp_id

    def where(self) -> str:
        """Where the run is and how to open it (the end-of-run message)."""
        command, url = ui_address(self.uri, self.experiment_id, self.run_id)
        lines = [f"MLflow run {self.run_id} in experiment {self.experiment!r} "
                 f"(id {self.experiment_id}), store {self.uri}"]
        if command:
            lines.append(f"start the UI: {command}")
        lines.append(f"open the run: {url}")
        return "\n".join(lines)

    def log_params(self, params: dict[str, Any]) -> None:
        from mlflow.entities import Param

        items = [Param(k, str(v)[:_MAX_PARAM_LEN]) for k, v in params.items()]
        for i in range(0, len(items), 100):
            _retry(self.client.log_batch, self.run_id, params=items[i : i + 100])

    def set_tags(self, tags: dict[str, str]) -> None:
        from mlflow.entities import RunTag

        _retry(self.client.log_batch, self.run_id, tags=[RunTag(k, v) for k, v in tags.items()])

    def log_metrics(self, metrics: dict[str, float], step: int) -> None:
        import time

        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        items = [Metric(k, v, ts, step) for k, v in metrics.items() if math.isfinite(v)]
        if items:
            _retry(self.client.log_batch, self.run_id, metrics=items)

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        path = os.fspath(path)
        if os.path.isdir(path):
            _retry(self.client.log_artifacts, self.run_id, path, artifact_path)
        else:
            _retry(self.client.log_artifact, self.run_id, path, artifact_path)

    def finish(self, status: str) -> None:
        _retry(self.client.set_terminated, self.run_id, status=status)
