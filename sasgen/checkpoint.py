"""Atomic run checkpoints (`ecosystem.md` §2.6, `search.md` §8).

After every outer iteration the whole search state (archives, scheduler and emitter state,
surrogate weights and optimizer state, dataset, generator states, counters, the MLflow run id)
is pickled to ``checkpoint.pkl`` in the run directory: written to a temporary file, flushed,
fsynced and renamed, so a run killed at any moment leaves either the previous or the new
checkpoint, never a torn one.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

import sasgen

__all__ = ["CheckpointError", "config_fingerprint", "save_checkpoint", "load_checkpoint",
           "CHECKPOINT_NAME"]

CHECKPOINT_NAME = "checkpoint.pkl"
FORMAT_VERSION = 1

# Keys that may differ between the original and the resumed invocation.
_VOLATILE = ("resume", "progress", "tracking", "eval", "checkpoint")


class CheckpointError(RuntimeError):
    """A checkpoint is corrupt or belongs to another config / version."""


def config_fingerprint(cfg: Any) -> str:
    """Hash of the config parts that determine the search (everything but volatile keys)."""
    container = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    container = {k: v for k, v in container.items() if k not in _VOLATILE}
    blob = json.dumps(container, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def save_checkpoint(run_dir: str | os.PathLike, payload: dict) -> Path:
    """Atomically writes ``payload`` (plus version info) to ``run_dir/checkpoint.pkl``."""
    run_dir = Path(run_dir)
    path = run_dir / CHECKPOINT_NAME
    tmp = run_dir / (CHECKPOINT_NAME + ".tmp")
    data = dict(payload, format_version=FORMAT_VERSION, sasgen_version=sasgen.__version__)
    with open(tmp, "wb") as f:
        pickle.dump(data, f, protocol=pickle.HIGHEST_PROTOCOL)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def load_checkpoint(run_dir: str | os.PathLike, *, fingerprint: str) -> dict:
    """Loads a checkpoint and refuses it if it is corrupt or was made by another config."""
    path = Path(run_dir)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        with open(path, "rb") as f:
            data = pickle.load(f)
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"corrupt checkpoint {path}: {exc}") from exc
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"checkpoint {path} has format {data.get('format_version') if isinstance(data, dict) else '?'}"
            f", this sasgen reads format {FORMAT_VERSION}"
        )
    if data.get("fingerprint") != fingerprint:
        raise CheckpointError(
            f"checkpoint {path} was made with a different config (fingerprint "
            f"{data.get('fingerprint')} != {fingerprint}); refusing to mix runs. Resume with the "
            "same overrides as the original run."
        )
    return data
