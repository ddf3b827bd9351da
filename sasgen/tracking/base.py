"""Tracker and sinks (Stable-Baselines3 ``Logger``/``KVWriter`` pattern)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

__all__ = ["Sink", "Tracker", "MemorySink", "JsonlSink", "flatten"]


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
    """Receives what the tracker logs. Every method is optional."""

    def log_params(self, params: dict[str, Any]) -> None: ...

    def set_tags(self, tags: dict[str, str]) -> None: ...

    def log_metrics(self, metrics: dict[str, float], step: int) -> None: ...

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None: ...

    def finish(self, status: str) -> None: ...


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


class JsonlSink(Sink):
    """Appends one JSON line per metrics call to ``path`` (a run's local metric record)."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def log_metrics(self, metrics, step):
        row = {"step": step}
        row.update({k: (None if isinstance(v, float) and math.isnan(v) else v)
                    for k, v in metrics.items()})
        with open(self.path, "a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()


class Tracker:
    """Fans every call out to its sinks.

    Args:
        sinks: Where things go (MLflow, a local JSONL file, memory).
    """

    def __init__(self, sinks: list[Sink] | None = None) -> None:
        self.sinks = list(sinks or [])

    def log_params(self, params: dict[str, Any]) -> None:
        for s in self.sinks:
            s.log_params(params)

    def set_tags(self, tags: dict[str, Any]) -> None:
        tags = {k: str(v) for k, v in tags.items()}
        for s in self.sinks:
            s.set_tags(tags)

    def log_metrics(self, metrics: dict[str, float], *, step: int) -> None:
        metrics = {k: float(v) for k, v in metrics.items()}
        for s in self.sinks:
            s.log_metrics(metrics, step)

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        for s in self.sinks:
            s.log_artifact(path, artifact_path)

    def finish(self, status: str = "FINISHED") -> None:
        for s in self.sinks:
            s.finish(status)

    @property
    def run_id(self) -> str | None:
        for s in self.sinks:
            rid = getattr(s, "run_id", None)
            if rid:
                return rid
        return None
