"""Test helpers importable from any test module (``pythonpath = ["tests"]`` in pyproject)."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from sasgen.config import register_configs

CONF_DIR = str(Path(__file__).resolve().parents[1] / "sasgen" / "conf")
register_configs()


def compose_config(overrides: list[str] | None = None) -> DictConfig:
    """Composes ``conf/config.yaml`` with overrides, as ``python -m sasgen`` would."""
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides or []))


def domain_values(name: str) -> dict:
    """The resolved values of ``conf/domain/<name>.yaml`` as a plain dict (single source)."""
    from omegaconf import OmegaConf

    cfg = compose_config([f"domain={name}"])
    return OmegaConf.to_container(cfg.domain, resolve=True, enum_to_str=True)
