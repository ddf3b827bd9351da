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


def interrupted_run(cfg: DictConfig, run_dir: Path, *, iterations: int):
    """What a run of ``cfg`` killed after ``iterations`` outer iterations leaves: its checkpoint
    in ``run_dir`` (created), to resume with ``resume=<run_dir>``. Returns the (closed)
    algorithm; ``cfg`` is the run's config (its fingerprint is the checkpoint's)."""
    from sasgen.checkpoint import config_fingerprint, save_checkpoint
    from sasgen.domains import build_domain
    from sasgen.eval import build_evaluator
    from sasgen.run import build_algorithm

    algo = build_algorithm(cfg, build_domain(cfg.domain))
    with build_evaluator(cfg.eval, cfg.domain) as evaluator:
        for _ in range(iterations):
            algo.iterate(evaluator)
    Path(run_dir).mkdir(parents=True)
    save_checkpoint(run_dir, {"algo": algo.state_dict(), "run_id": None,
                              "fingerprint": config_fingerprint(cfg)})
    algo.close()
    return algo
