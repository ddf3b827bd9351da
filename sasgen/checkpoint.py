"""Atomic, signed run checkpoints (README, "Checkpoint and resume").

After every outer iteration the whole search state (archives, scheduler and emitter state,
surrogate weights and optimizer state, dataset, generator states, counters, the MLflow run id)
is pickled to ``checkpoint.pkl`` in the run directory: written to a temporary file, flushed,
fsynced and renamed, so a run killed at any moment leaves either the previous or the new
checkpoint, never a torn one.

Unpickling runs code, so a checkpoint is only unpickled after its signature checks out: the
file starts with a magic line and an HMAC-SHA256 of the pickle under this user's sasgen key
(``~/.config/sasgen/checkpoint.key``, created with mode 0600 on first use;
``SASGEN_CHECKPOINT_KEY`` names another file, e.g. a key shared by a cluster's nodes). A file
that sasgen did not write with that key is refused before any byte of it is unpickled.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import json
import os
import pickle
import secrets
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

import sasgen

__all__ = ["CheckpointError", "config_fingerprint", "save_checkpoint", "load_checkpoint",
           "read_checkpoint", "CHECKPOINT_NAME"]

CHECKPOINT_NAME = "checkpoint.pkl"
FORMAT_VERSION = 2
_MAGIC = b"SASGEN-CHECKPOINT 2\n"
KEY_ENV = "SASGEN_CHECKPOINT_KEY"

# Keys that may differ between the original and the resumed invocation.
# Keys that may change between a run and its resume. ``device``: a checkpoint written on a GPU
# resumes on a CPU and back (the surrogate is pickled device-free and moved on resume).
_VOLATILE = ("resume", "progress", "tracking", "eval", "checkpoint", "device")


class CheckpointError(RuntimeError):
    """A checkpoint is corrupt or belongs to another config / version."""


def config_fingerprint(cfg: Any) -> str:
    """Hash of the config parts that determine the search (everything but volatile keys).

    The domain and the algorithm count as their schemas type them: the same run with or
    without a schema's defaults spelled out has one fingerprint. A node typed already (the
    run's config, :attr:`sasgen.assembly.Validated.cfg`) is taken as it is; a plain one is
    typed here.
    """
    def typed(key: str) -> bool:
        node = cfg.get(key) if isinstance(cfg, DictConfig) else None
        return isinstance(node, DictConfig) and dataclasses.is_dataclass(OmegaConf.get_type(node))

    plain_domain, plain_algo = not typed("domain"), not typed("algo")
    container = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    container = {k: v for k, v in container.items() if k not in _VOLATILE}
    if isinstance(container.get("domain"), dict) and plain_domain:
        from sasgen.domains import domain_settings

        container["domain"] = OmegaConf.to_container(domain_settings(container["domain"]),
                                                     resolve=True, enum_to_str=True)
    if isinstance(container.get("algo"), dict) and plain_algo:
        from sasgen.algorithms.registry import algorithm_settings

        container["algo"] = OmegaConf.to_container(algorithm_settings(container["algo"]),
                                                   resolve=True, enum_to_str=True)
    blob = json.dumps(container, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def key_path() -> Path:
    """Where this user's checkpoint key lives."""
    env = os.environ.get(KEY_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "sasgen" / "checkpoint.key"


def _key(*, create: bool) -> bytes:
    path = key_path()
    if path.exists():
        return path.read_bytes()
    if not create:
        raise CheckpointError(
            f"no checkpoint key at {path}: this checkpoint was signed with another key (copy "
            f"the key of the machine that wrote it there, or set {KEY_ENV})")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.write(fd, secrets.token_bytes(32))
    finally:
        os.close(fd)
    return path.read_bytes()


def _sign(blob: bytes, key: bytes) -> bytes:
    return hmac.new(key, blob, hashlib.sha256).digest()


def save_checkpoint(run_dir: str | os.PathLike, payload: dict) -> Path:
    """Atomically writes ``payload`` (plus version info), signed, to ``run_dir/checkpoint.pkl``."""
    run_dir = Path(run_dir)
    path = run_dir / CHECKPOINT_NAME
    tmp = run_dir / (CHECKPOINT_NAME + ".tmp")
    data = dict(payload, format_version=FORMAT_VERSION, sasgen_version=sasgen.__version__)
    blob = pickle.dumps(data, protocol=pickle.HIGHEST_PROTOCOL)
    with open(tmp, "wb") as f:
        f.write(_MAGIC)
        f.write(_sign(blob, _key(create=True)))
        f.write(blob)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def load_checkpoint(run_dir: str | os.PathLike, *, fingerprint: str) -> dict:
    """Loads a checkpoint and refuses it if it is corrupt, unsigned, of another version, or
    was made by another config."""
    data, path = _read(run_dir)
    if data.get("fingerprint") != fingerprint:
        raise CheckpointError(
            f"checkpoint {path} was made with a different config (fingerprint "
            f"{data.get('fingerprint')} != {fingerprint}); refusing to mix runs. Resume with the "
            "same overrides as the original run."
        )
    return data


def read_checkpoint(run_dir: str | os.PathLike) -> dict:
    """A signed checkpoint's content without the config check (inspection, tests)."""
    return _read(run_dir)[0]


def _read(run_dir: str | os.PathLike) -> tuple[dict, Path]:
    path = Path(run_dir)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise CheckpointError(f"no checkpoint at {path}")
    raw = path.read_bytes()
    if not raw.startswith(_MAGIC):
        raise CheckpointError(
            f"{path} is not a checkpoint this sasgen wrote (format {FORMAT_VERSION}: signed); "
            "refusing to unpickle it")
    digest, blob = raw[len(_MAGIC):len(_MAGIC) + 32], raw[len(_MAGIC) + 32:]
    if not hmac.compare_digest(digest, _sign(blob, _key(create=False))):
        raise CheckpointError(
            f"checkpoint {path} does not carry this user's sasgen signature (written elsewhere, "
            f"with another key, or modified); refusing to unpickle it. Key: {key_path()}")
    try:
        data = pickle.loads(blob)
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"corrupt checkpoint {path}: {exc}") from exc
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"checkpoint {path} has format {data.get('format_version') if isinstance(data, dict) else '?'}"
            f", this sasgen reads format {FORMAT_VERSION}"
        )
    if data.get("sasgen_version") != sasgen.__version__:
        raise CheckpointError(
            f"checkpoint {path} was written by sasgen {data.get('sasgen_version')}, this is "
            f"{sasgen.__version__}; resume with the version that started the run")
    return data, path
