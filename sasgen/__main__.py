"""``python -m sasgen``: one experiment per invocation; ``-m`` sweeps (Hydra multirun)."""

from __future__ import annotations

import re
import sys
import textwrap
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from sasgen.config import register_configs

CONF_DIR = str(Path(__file__).resolve().parent / "conf")

register_configs()

#: What each config group selects (``--help``); the choices are read from the config folder.
_GROUPS = {
    "algo": "search algorithm and its pyribs settings",
    "domain": "scenario domain and its domain-dependent search settings",
    "surrogate": "surrogate architecture and training (sas, dsas)",
    "eval": "where evaluations run",
    "experiment": "bundles of the paper's studies (override everything above)",
    "hydra/launcher": "presets of sweep launchers for -m",
}

_KEYS = (
    ("seed=N", "run seed (default 0)"),
    ("budget=N", "real evaluations (default 10000, the paper's)"),
    ("device=auto|cpu|cuda", "surrogate training and inference"),
    ("tracking.uri=URI", "MLflow store (default $MLFLOW_TRACKING_URI, else sqlite:///mlflow.db)"),
    ("tracking.experiment=NAME", "MLflow experiment (default sasgen)"),
    ("progress=false", "no progress bar"),
    ("resume=DIR", "continue the run in DIR from its checkpoint"),
)

_EXAMPLES = (
    ("python -m sasgen budget=600", "CMA-MAE on teleoperation, 600 evaluations"),
    ("python -m sasgen algo=dsas domain=collab1 seed=1", "DSAS on collaboration I"),
    ("python -m sasgen -m algo=random,cma_mae domain=teleop seed=1,2 budget=300",
     "a sweep of 4 runs, nested under one MLflow parent run"),
)


def _choices(group: str) -> list[str]:
    """The YAML choices of a config group (the typed schemas are not choices)."""
    folder = Path(CONF_DIR) / group
    return sorted(p.stem for p in folder.glob("*.yaml") if not p.stem.endswith("_schema"))


def help_text() -> str:
    """The text of ``python -m sasgen --help``: description, config groups, keys, examples."""
    lines = [
        "usage: python -m sasgen [-m] [group=choice ...] [key=value ...]",
        "",
        "Surrogate-assisted generation of human-robot interaction scenarios: quality-diversity",
        "search (DSAS, SAS, CMA-MAE, MAP-Elites, random search) for scenarios in which a",
        "simulated robot performs badly. Results go to MLflow and to outputs/<date>/<time>_...",
        "",
        "config groups (group=choice):",
    ]
    for group, what in _GROUPS.items():
        choices = _choices(group)
        if choices:
            lines.append(f"  {group:<15} {what}")
            lines += textwrap.wrap(", ".join(choices), width=88, initial_indent=" " * 20,
                                   subsequent_indent=" " * 20)
    lines += ["", "common keys (any config value can be overridden as key=value):"]
    lines += [f"  {k:<26} {what}" for k, what in _KEYS]
    lines += ["", "examples:"]
    for cmd, what in _EXAMPLES:
        lines += [f"  {cmd}", f"      {what}"]
    lines += ["", "more: --cfg job prints the composed config of the given overrides,",
              "      --hydra-help lists Hydra's own flags, README.md explains every option.", ""]
    return "\n".join(lines)


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def experiment(cfg: DictConfig) -> float:
    """Runs one experiment and returns its final QD-score (for Hydra sweepers)."""
    from sasgen.checkpoint import CheckpointError
    from sasgen.config import ConfigError, validate

    try:
        # Before the heavy imports (pyribs, torch, pybullet, mlflow: seconds): a bad value fails
        # at once, with one line naming its key.
        validate(cfg, check_services=True)
        from sasgen.run import run

        hc = HydraConfig.get()
        overrides = " ".join(hc.overrides.task)
        multirun = hc.mode is not None and hc.mode.name == "MULTIRUN"
        result = run(cfg, output_dir=hc.runtime.output_dir,
                     tags={"hydra_overrides": overrides,
                           "hydra_job": str(hc.job.num) if multirun else "single"},
                     launcher=hc.launcher if multirun else None)
    except (ConfigError, CheckpointError) as exc:
        # A bad value or an unusable checkpoint: one clean line, exit status 2, no traceback.
        print(f"sasgen: error: {exc}", file=sys.stderr)
        sys.exit(2)
    return float(result.metrics.get("archive/qd_score", 0.0))


def composition_error(argv: list[str]) -> str | None:
    """Composes ``argv``'s overrides as Hydra will and returns one line naming what is wrong
    (an unknown key, a bad choice of a group or an enum), or None when they compose.

    Only for a single run without Hydra flags (``-m`` sweeps, ``--cfg`` and the like are left to
    Hydra), and without ``hydra.*`` / ``hydra/*`` overrides, which compose with Hydra's config.
    """
    if any(a.startswith("-") for a in argv):
        return None
    overrides = [a for a in argv if not a.lstrip("+~").startswith(("hydra.", "hydra/"))]
    from hydra import compose, initialize_config_dir

    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            compose("config", overrides=overrides)
    except Exception as exc:  # noqa: BLE001 - any composition failure is reported in one line
        cause = exc.__cause__ or exc
        key = getattr(cause, "full_key", None)
        text = str(cause).strip().splitlines()[0] if str(cause).strip() else type(cause).__name__
        missing = re.search(r"Could not find '([^']+)/([^']+)'", text)
        if missing:
            group, name = missing.groups()
            return (f"invalid config: {group}: no choice {name!r}; choices: "
                    f"{', '.join(_choices(group))}")
        return f"invalid config: {key}: {text}" if key else f"invalid config: {text}"
    return None


def main() -> None:
    """The ``sasgen`` command: ``--help`` / ``-h`` print :func:`help_text`, all else goes to Hydra."""
    argv = sys.argv[1:]
    if any(a in ("-h", "--help") for a in argv):
        print(help_text())
        return
    error = composition_error(argv)
    if error is not None:
        # The same one line and exit status as a bad value (validate), before Hydra's own
        # multi-line message and before any output folder is made.
        print(f"sasgen: error: {error}", file=sys.stderr)
        sys.exit(2)
    experiment()


if __name__ == "__main__":
    main()
