"""Tracker and sinks (Stable-Baselines3 ``Logger``/``KVWriter`` pattern)."""

from __future__ import annotations

import json
import logging
import math
import os
from pathlib import Path
from typing import Any

log = logging.getLogger("sasgen")

__all__ = ["RECORD_FILES", "RUN_UID_TAG", "metric_rows", "Sink", "Tracker", "MemorySink", "JsonlSink", "flatten"]


def flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    """Flattens a nested dict to dotted keys (config -> params)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


class Sink:
    """Receives what the tracker logs. Every method is optional.

    A ``remote`` sink (a tracking server or database) may fail during a run: the tracker then
    logs the error once and goes on without it, since the run's local record (the JSONL sink,
    the checkpoint, the artifacts in the run folder) keeps everything.
    """

    remote = False

    def log_params(self, params: dict[str, Any]) -> None: ...

    def set_tags(self, tags: dict[str, str]) -> None: ...

    def log_metrics(self, metrics: dict[str, float], step: int) -> None: ...

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None: ...

    def finish(self, status: str) -> None: ...

    def where(self) -> str | None:
        """Where the sink keeps the run and how to look at it, for the end-of-run message."""
        return None


class MemorySink(Sink):
    """Keeps everything in memory (tests)."""

    def __init__(self) -> None:
        self.params: dict[str, Any] = {}
        self.tags: dict[str, str] = {}
        self.metrics: list[tuple[int, dict[str, float]]] = []
        self.artifacts: list[tuple[str, str | None]] = []
        self.status: str | None = None

    def log_params(self, params):
        self.params.update(params)

    def set_tags(self, tags):
        self.tags.update(tags)

    def log_metrics(self, metrics, step):
        self.metrics.append((step, dict(metrics)))

    def log_artifact(self, path, artifact_path=None):
        self.artifacts.append((str(path), artifact_path))

    def finish(self, status):
        self.status = status

    def series(self, key: str) -> list[tuple[int, float]]:
        return [(s, m[key]) for s, m in self.metrics if key in m]


#: Tag with a run's unique id, set when the run is created: it is in the run's local record
#: and in every MLflow store the run reaches (:mod:`sasgen.tracking.upload`).
RUN_UID_TAG = "sasgen.run_uid"
#: The files of a run's local record besides ``metrics.jsonl`` (:class:`JsonlSink`): what
#: ``python -m sasgen.tracking.upload`` needs to rebuild the MLflow run from the folder alone.
RECORD_FILES = {"params": "params.json", "tags": "tags.json", "artifacts": "artifacts.json"}


class JsonlSink(Sink):
    """A run's local record in its folder: one JSON line per metrics call in ``path``
    (``metrics.jsonl``), and beside it the params, the tags and the list of artifacts the run
    logged (:data:`RECORD_FILES`; each file rewritten whole, through a temporary file, at each
    call). :mod:`sasgen.tracking.upload` turns the folder into an MLflow run, so a run made
    with ``tracking.enabled=false`` or away from its store can still be tracked."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def _merge(self, name: str, values: dict[str, Any]) -> None:
        path = self.path.parent / RECORD_FILES[name]
        data = json.loads(path.read_text()) if path.exists() else {}
        data.update(values)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        os.replace(tmp, path)

    def log_params(self, params):
        self._merge("params", {k: str(v) for k, v in params.items()})

    def set_tags(self, tags):
        self._merge("tags", {k: str(v) for k, v in tags.items()})

    def log_artifact(self, path, artifact_path=None):
        """Records ``path`` (relative to the run folder where it lies inside it) under its
        artifact folder ``artifact_path``; the file stays where it is."""
        path = Path(path).resolve()
        try:
            rel = str(path.relative_to(self.path.parent.resolve()))
        except ValueError:
            rel = str(path)
        self._merge("artifacts", {rel: artifact_path or ""})

    def log_metrics(self, metrics, step):
        row = {"step": step}
        row.update({k: (None if isinstance(v, float) and math.isnan(v) else v)
                    for k, v in metrics.items()})
        with open(self.path, "a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()


def metric_rows(path: str | os.PathLike):
    """``(step, metrics)`` per line of a local ``metrics.jsonl`` (:class:`JsonlSink`), the
    missing (NaN) values left out: what a lost MLflow run is rebuilt from (a resume, and
    :mod:`sasgen.tracking.upload`)."""
    for line in Path(path).read_text().splitlines():
        if line.strip():
            row = json.loads(line)
            step = int(row.pop("step"))
            yield step, {k: float(v) for k, v in row.items() if v is not None}


class Tracker:
    """Fans every call out to its sinks.

    Args:
        sinks: Where things go (MLflow, a local JSONL file, memory).
    """

    def __init__(self, sinks: list[Sink] | None = None) -> None:
        self.sinks = list(sinks or [])
        self.lost: list[Sink] = []  # remote sinks that failed and were dropped

    def _each(self, method: str, *args: Any) -> None:
        for s in list(self.sinks):
            try:
                getattr(s, method)(*args)
            except Exception as exc:  # noqa: BLE001 - a remote store can fail in many ways
                if not s.remote:
                    raise
                self.sinks.remove(s)
                self.lost.append(s)
                log.error("tracking: %s failed (%s: %s); the run goes on with its local record "
                          "(metrics.jsonl, checkpoint, artifacts in the run folder); resume it "
                          "to log to the store again", type(s).__name__, type(exc).__name__, exc)

    def log_params(self, params: dict[str, Any]) -> None:
        self._each("log_params", params)

    def set_tags(self, tags: dict[str, Any]) -> None:
        self._each("set_tags", {k: str(v) for k, v in tags.items()})

    def log_metrics(self, metrics: dict[str, float], *, step: int) -> None:
        self._each("log_metrics", {k: float(v) for k, v in metrics.items()}, step)

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        self._each("log_artifact", path, artifact_path)

    def finish(self, status: str = "FINISHED") -> None:
        self._each("finish", status)

    def where(self) -> list[str]:
        """What the working sinks say about where the run is (:meth:`Sink.where`)."""
        out = []
        for s in self.sinks:
            try:
                text = s.where()
            except Exception:  # noqa: BLE001 - only a message
                text = None
            if text:
                out.append(text)
        return out

    @property
    def run_id(self) -> str | None:
        for s in self.sinks + self.lost:
            rid = getattr(s, "run_id", None)
            if rid:
                return rid
        return None
