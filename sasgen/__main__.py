"""``python -m sasgen``: one experiment per invocation; ``-m`` sweeps (Hydra multirun)."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from sasgen.config import register_configs

CONF_DIR = str(Path(__file__).resolve().parent / "conf")

register_configs()


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> float:
    """Runs one experiment and returns its final QD-score (for Hydra sweepers)."""
    from sasgen.checkpoint import CheckpointError
    from sasgen.config import ConfigError
    from sasgen.run import run

    hc = HydraConfig.get()
    overrides = " ".join(hc.overrides.task)
    multirun = hc.mode is not None and hc.mode.name == "MULTIRUN"
    try:
        result = run(cfg, output_dir=hc.runtime.output_dir,
                     tags={"hydra_overrides": overrides,
                           "hydra_job": str(hc.job.num) if multirun else "single"},
                     launcher=hc.launcher if multirun else None)
    except (ConfigError, CheckpointError) as exc:
        # A bad value or an unusable checkpoint: one clean line, exit status 2, no traceback.
        print(f"sasgen: error: {exc}", file=sys.stderr)
        sys.exit(2)
    return float(result.metrics.get("archive/qd_score", 0.0))


if __name__ == "__main__":
    main()
