"""``python -m sasgen``: one experiment per invocation; ``-m`` sweeps (Hydra multirun)."""

from __future__ import annotations

import logging
import os
import re
import shlex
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
    ("python -m sasgen experiment=fast algo=dsas domain=<name> seed=1",
     "DSAS with the fast CPU preset on a domain of the list above: 2,000 evaluations in minutes"),
    ("python -m sasgen algo=cma_mae budget=600",
     "a baseline on the default domain, 600 evaluations"),
    ("python -m sasgen -m algo=random,cma_mae seed=1,2 budget=300",
     "a sweep of 4 runs, nested under one MLflow parent run"),
    ("python -m sasgen hydra.searchpath=[file://DIR/conf] domain=<name>",
     "a domain of your own (docs/extending.md): its module on PYTHONPATH"),
)

#: The other commands, on the runs a store holds.
_COMMANDS = (
    ("python -m sasgen.report", "tables, curves, heatmaps and statistics of the stored runs"),
    ("python -m sasgen.inspect.explore run_id=<id>", "the scenario explorer of one run"),
    ("python -m sasgen.inspect.replay run_id=<id> best", "re-simulate and draw a scenario"),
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
    lines += ["", "The paper's SAS/DSAS settings (10,000 inner iterations, 100 epochs) assume a GPU:",
              "on a CPU a 10,000-evaluation run takes about a day; experiment=fast takes minutes",
              "(README, \"Fast preset\"; experiment=cpu_preset is the earlier, slower one).", "",
              "after a run:"]
    for cmd, what in _COMMANDS:
        lines += [f"  {cmd}", f"      {what}"]
    lines += ["", "more: --cfg job prints the composed config of the given overrides,",
              "      --hydra-help lists Hydra's own flags; README.md and docs/ explain the options.", ""]
    return "\n".join(lines)


#: Set once Hydra has composed the config and created the job's folder: an exception before
#: that is a bad override (composition, the run folder), reported in one line.
_task_started = False

#: Whether the launch folder had an ``outputs/`` before Hydra made the run's folder in it: a
#: rejected config removes an ``outputs/`` it leaves empty only when this launch created it.
_outputs_existed = True


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def experiment(cfg: DictConfig) -> float:
    """Runs one experiment and returns its final QD-score (for Hydra sweepers)."""
    global _task_started
    _task_started = True
    from sasgen.assembly import assemble, validate
    from sasgen.checkpoint import CheckpointError
    from sasgen.config import ConfigError

    try:
        # Before the heavy imports (pyribs, torch, pybullet, mlflow: seconds): a bad value fails
        # at once, with one line naming its key. The domain built here is the run's.
        validated = validate(cfg, check_services=True)
        from sasgen.run import run

        hc = HydraConfig.get()
        overrides = " ".join(hc.overrides.task)
        multirun = hc.mode is not None and hc.mode.name == "MULTIRUN"
        if not multirun:
            scale_notice(validated.cfg, list(hc.overrides.task))
        assembly = assemble(validated, output_dir=hc.runtime.output_dir,
                            launcher=hc.launcher if multirun else None)
        result = run(assembly, tags={"hydra_overrides": overrides,
                                     "hydra_job": str(hc.job.num) if multirun else "single"})
    except (ConfigError, CheckpointError) as exc:
        # A bad value or an unusable checkpoint: one clean line, exit status 2, no traceback.
        if isinstance(exc, ConfigError) and not cfg.get("resume"):
            discard_rejected_run_folder(Path(HydraConfig.get().runtime.output_dir))
        print(f"sasgen: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt as exc:
        # Ctrl-C or SIGTERM: one line with where the run stopped and the exact resume command,
        # then the shell's status for the signal (130 / 143) instead of a traceback.
        from sasgen.run import RunInterrupted

        if not isinstance(exc, RunInterrupted):  # before the run loop started: nothing to keep
            print("sasgen: interrupted before the run started; nothing to resume", file=sys.stderr)
            sys.exit(130)
        print(exc.message(resume_command(list(HydraConfig.get().overrides.task), exc.output_dir)),
              file=sys.stderr)
        sys.exit(exc.exit_status)
    return float(result.metrics.get("archive/qd_score", 0.0))


def discard_rejected_run_folder(run_dir: Path) -> None:
    """Removes the folder Hydra made for a run whose config was rejected, when it holds only
    Hydra's own files (``.hydra/``, the job's ``*.log``), its dated parent folders left empty
    under ``outputs/``, and ``outputs/`` itself when this launch created it and it is left
    empty: a rejected config leaves nothing behind. A folder with anything else in it (a run's
    files, a user's) is kept."""
    import shutil

    try:
        entries = list(run_dir.iterdir())
    except OSError:
        return
    if not all(e.name == ".hydra" or (e.is_file() and e.suffix == ".log") for e in entries):
        return
    for handler in logging.getLogger().handlers:  # Hydra's file handler holds the job log
        if isinstance(handler, logging.FileHandler) and Path(handler.baseFilename).parent == run_dir:
            handler.close()
    shutil.rmtree(run_dir, ignore_errors=True)
    parent = run_dir.parent
    for _ in range(2):  # outputs/<date>/<time>: the date folder, then nothing above outputs/
        if parent.name == "outputs" or not parent.is_dir() or any(parent.iterdir()):
            break
        parent.rmdir()
        parent = parent.parent
    if (not _outputs_existed and parent.is_dir() and not any(parent.iterdir())
            and parent.resolve() == (Path.cwd() / "outputs").resolve()):
        parent.rmdir()  # the outputs/ this launch created


def resume_command(task_overrides: list[str], run_dir: os.PathLike) -> str:
    """``python -m sasgen <the run's overrides> resume=<run_dir>``: the checkpoint's config
    fingerprint needs the same overrides (:mod:`sasgen.checkpoint`)."""
    keep = [o for o in task_overrides if not o.startswith(("resume=", "+resume=", "++resume="))]
    return shlex.join(["python", "-m", "sasgen", *keep, f"resume={run_dir}"])


#: Inner iterations in a whole run above which a CPU run of SAS / DSAS takes hours (the CPU
#: preset runs about 10,000: 500 per outer iteration; the paper's settings about 990,000).
PAPER_SCALE_INNER_ITERATIONS = 100_000


def scale_notice(cfg: DictConfig, task_overrides: list[str]) -> None:
    """Before a SAS / DSAS run at (about) the paper's scale on a CPU, one line saying so, with
    the preset command that finishes in minutes; the run itself logs the projected hours once
    its first retrain and inner iterations are measured (:mod:`sasgen.algorithms.projection`)."""
    from sasgen.algorithms.projection import inner_iterations_of_run, surrogate_runs_on_cpu

    total = inner_iterations_of_run(cfg)
    if total < PAPER_SCALE_INNER_ITERATIONS or not surrogate_runs_on_cpu(cfg):
        return
    preset = shlex.join(["python", "-m", "sasgen", "experiment=fast",
                         *[o for o in task_overrides
                           if not o.startswith(("experiment=", "budget=", "algo.inner_itrs="))]])
    print(f"sasgen: note: {cfg.algo.name} with {int(cfg.algo.inner_itrs):,} inner iterations per "
          f"outer iteration (about {total:,} in all) and {int(cfg.budget):,} evaluations runs for "
          f"many hours on a CPU; the hours projected from this machine follow its first retrain. "
          f"In minutes: {preset}", file=sys.stderr)


def composition_message(exc: BaseException) -> str:
    """One line naming what is wrong with the overrides, from Hydra's composition error (an
    unknown key or group choice, a wrong type or enum value) or a run folder it cannot make."""
    cause = exc
    while cause.__cause__ is not None and not getattr(cause, "full_key", None):
        cause = cause.__cause__
    text = str(cause).strip()
    first = text.splitlines()[0] if text else type(cause).__name__
    missing = re.search(r"Could not find '([^']+)/([^']+)'", text)
    if missing:
        group, name = missing.groups()
        options = re.findall(r"^\t(\S+)$", text, flags=re.M)
        choices = options or _choices(group)
        hint = ""
        if group in ("domain", "algo", "surrogate", "experiment"):
            hint = (f" (your own {group} configs, e.g. conf/{group}/{name}.yaml outside the "
                    f"package, need hydra.searchpath=[file://$PWD/conf]: docs/extending.md §4)")
        return (f"invalid config: {group}: no choice {name!r}; choices: {', '.join(choices)}"
                f"{hint}")
    if isinstance(cause, OSError):
        where = cause.filename or ""
        return (f"invalid config: hydra.run.dir: cannot create the run folder {where} "
                f"({cause.strerror or cause})")
    key = getattr(cause, "full_key", None)
    return f"invalid config: {key}: {first}" if key else f"invalid config: {first}"


def resume_in_place(argv: list[str]) -> list[str]:
    """A single run's ``resume=DIR`` also sets Hydra's run folder to DIR, with no ``.hydra/``
    copy: the resumed run writes into its own folder (its log appends to ``sasgen.log``) and
    leaves no second folder behind. An explicit ``hydra.run.dir=`` wins."""
    if any(a in ("-m", "--multirun") for a in argv):
        return argv
    given = [a.split("=", 1)[1] for a in argv if a.startswith(("resume=", "+resume=", "++resume="))]
    if not given or given[-1] in ("", "null") or any(a.startswith("hydra.run.dir=") for a in argv):
        return argv
    return [*argv, f"hydra.run.dir={given[-1]}", "hydra.output_subdir=null"]


def main() -> None:
    """The ``sasgen`` command: ``--help`` / ``-h`` print :func:`help_text`, all else goes to Hydra.

    Hydra composes the config once. Its errors reach this function (``HYDRA_FULL_ERROR``) so
    that a bad override is one line and exit status 2, like a bad value
    (:func:`sasgen.assembly.validate`), instead of Hydra's multi-line message; an error inside a
    run keeps its full traceback.
    """
    argv = sys.argv[1:]
    if any(a in ("-h", "--help") for a in argv):
        print(help_text())
        return
    os.environ["HYDRA_FULL_ERROR"] = "1"
    sys.argv[1:] = resume_in_place(argv)
    global _outputs_existed
    _outputs_existed = (Path.cwd() / "outputs").exists()
    try:
        experiment()
    except Exception as exc:  # noqa: BLE001 - composition failures are reported in one line
        if _task_started:
            raise
        print(f"sasgen: error: {composition_message(exc)}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
