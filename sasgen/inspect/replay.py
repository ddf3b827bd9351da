"""Scenario replay: re-simulate one archived elite of a run and render it.

    python -m sasgen.inspect.replay run_id=<id> [best | cell=i,j | measures=m1,m2]
        [tracking.uri=sqlite:///mlflow.db] [out=reports/replay/<id>/<pick>]

Fetches the run's composed config (``config/config.yaml``) and final archive
(``archive/final_archive.parquet``), picks an elite (best objective, a grid cell, or the elite
nearest to a measure-space query), rebuilds the domain from the config, re-simulates the elite's
raw solution with its stored evaluation seed (``record=True``), checks that the objective and the
measures equal the archived ones exactly, and writes

- ``topdown.png``: tables, placement regions, goals, robot EE path (and human path) with time marks
  (paper Fig. 5 / Fig. 10), titled with the episode's outcome (reached the goal at t, or timed
  out);
- ``scene.gif``: a PyBullet TinyRenderer animation of the episode, framing the whole arm, with
  the goals labelled;
- ``replay.json``: the pick, the stored and re-simulated numbers, the verdict and the
  ``outcome`` (``status``: ``reached_goal`` / ``completed`` / ``timed_out`` / ``failed``,
  ``time``, ``max_time``, ``text``);
- ``trajectory.npz``: the recorded trajectories;

to ``out`` and as artifacts ``replay/<pick>/`` of the replayed run. Exit status 0 when the
replay reproduced the archive exactly, 1 when it did not, 2 on a usage error.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sasgen.domains.base import Domain, EpisodeOutcome
from sasgen.inspect.config import ReplayConfig
from sasgen.report.config import UsageError, run_command
from sasgen.report.runs import client_for, download_artifact

__all__ = [
    "Elite",
    "ReplayCheck",
    "ReplayOutcome",
    "check_replay",
    "main",
    "pick_elite",
    "replay",
    "replay_title",
]

log = logging.getLogger("sasgen.report")


@dataclasses.dataclass
class Elite:
    """One elite of a final archive.

    Attributes:
        pick: How it was chosen (``best``, ``cell_3_40``, ``measures_0.1_0.05``).
        row: Its row in the archive data frame.
        index: Flat cell index.
        cell: Grid indices.
        solution: The raw solution as archived.
        objective: Archived objective.
        measures: Archived measures.
        seed: Archived evaluation seed.
        search_objective: Archived regularized objective (nan when not stored).
    """

    pick: str
    row: int
    index: int
    cell: tuple[int, ...]
    solution: np.ndarray
    objective: float
    measures: np.ndarray
    seed: int
    search_objective: float


@dataclasses.dataclass
class ReplayCheck:
    """Archived vs re-simulated numbers of an elite.

    Attributes:
        ok: The re-simulation succeeded.
        reason: Failure reason ("" when ok).
        exact: Objective, measures (and the regularized objective when archived) are equal.
        objective: ``(archived, replayed)``.
        measures: ``(archived, replayed)`` lists.
        search_objective: ``(archived, replayed)``.
        objective_abs_diff: ``|archived − replayed|``.
        measures_max_abs_diff: Largest measure difference.
    """

    ok: bool
    reason: str
    exact: bool
    objective: tuple[float, float]
    measures: tuple[list[float], list[float]]
    search_objective: tuple[float, float]
    objective_abs_diff: float
    measures_max_abs_diff: float


@dataclasses.dataclass
class ReplayOutcome:
    """What :func:`replay` produced.

    Attributes:
        out: Output folder.
        files: Files written there.
        elite: The replayed elite.
        check: The reproduction check.
        used_joints: Whether the GIF posed the arm from recorded joint configurations.
        artifact_path: Where the files went in the run's artifacts (None: not logged).
        outcome: How the re-simulated episode ended.
        title: The top-down figure's title (its first line is the outcome).
    """

    out: Path
    files: list[Path]
    elite: Elite
    check: ReplayCheck
    used_joints: bool | None
    artifact_path: str | None
    outcome: EpisodeOutcome | None = None
    title: str = ""


def _columns(df: pd.DataFrame, prefix: str) -> list[str]:
    cols = [c for c in df.columns if c.startswith(prefix) and c[len(prefix):].isdigit()]
    return sorted(cols, key=lambda c: int(c[len(prefix):]))


def _parse_floats(text: str, n: int, key: str) -> list[float]:
    parts = [p for p in str(text).replace(" ", "").split(",") if p]
    if len(parts) != n:
        raise UsageError(f"{key} needs {n} comma-separated values, got {text!r}")
    try:
        return [float(p) for p in parts]
    except ValueError as exc:
        raise UsageError(f"{key}: {exc}") from exc


def pick_elite(
    archive: pd.DataFrame,
    *,
    dims: Sequence[int],
    ranges: Sequence[Sequence[float]],
    cell: str | None = None,
    measures: str | None = None,
) -> Elite:
    """Chooses the elite to replay.

    Args:
        archive: The final archive (pyribs ArchiveDataFrame columns).
        dims: Final-archive cells per measure.
        ranges: ``(low, high)`` per measure.
        cell: ``"i,j"``: the elite of this grid cell.
        measures: ``"m1,m2"``: the elite nearest to this point, distances measured in units of
            each measure's range (so both measures weigh the same).
        (neither): the elite with the highest objective (first on ties).

    Raises:
        UsageError: On a malformed query.
        LookupError: When the archive is empty or the cell holds no elite.
    """
    if cell is not None and measures is not None:
        raise UsageError("give cell=... or measures=... (or best), not both")
    if archive.empty:
        raise LookupError("the final archive is empty")
    dims = tuple(int(d) for d in dims)
    index = archive["index"].to_numpy(dtype=np.int64)
    if cell is not None:
        want = tuple(int(round(v)) for v in _parse_floats(cell, len(dims), "cell"))
        if any(not 0 <= w < d for w, d in zip(want, dims)):
            raise UsageError(f"cell {want} is outside the archive grid {dims}")
        flat = int(np.ravel_multi_index(want, dims))
        rows = np.flatnonzero(index == flat)
        if rows.size == 0:
            occupied = np.stack(np.unravel_index(index, dims), axis=1)
            near = occupied[np.argsort(np.abs(occupied - np.array(want)).sum(axis=1))[:5]]
            raise LookupError(f"cell {want} holds no elite; nearest occupied cells: "
                              f"{[tuple(int(v) for v in c) for c in near]}")
        row, pick = int(rows[0]), "cell_" + "_".join(str(w) for w in want)
    elif measures is not None:
        mcols = _columns(archive, "measures_")
        query = np.array(_parse_floats(measures, len(mcols), "measures"))
        span = np.array([float(hi) - float(lo) for lo, hi in ranges])
        dist = np.linalg.norm((archive[mcols].to_numpy() - query) / span, axis=1)
        row = int(np.argmin(dist))
        pick = "measures_" + "_".join(f"{v:g}" for v in query)
    else:
        row, pick = int(np.argmax(archive["objective"].to_numpy())), "best"
    rec = archive.iloc[row]
    flat = int(rec["index"])
    return Elite(
        pick=pick, row=row, index=flat,
        cell=tuple(int(v) for v in np.unravel_index(flat, dims)),
        solution=rec[_columns(archive, "solution_")].to_numpy(dtype=np.float64),
        objective=float(rec["objective"]),
        measures=rec[_columns(archive, "measures_")].to_numpy(dtype=np.float64),
        seed=int(rec["seed"]) if "seed" in rec else 0,
        search_objective=float(rec["search_objective"]) if "search_objective" in rec else math.nan,
    )


def check_replay(elite: Elite, result: Any) -> ReplayCheck:
    """Compares a re-simulated :class:`~sasgen.domains.ScenarioResult` with the archive."""
    if not result.ok:
        return ReplayCheck(ok=False, reason=result.reason, exact=False,
                           objective=(elite.objective, math.nan),
                           measures=(elite.measures.tolist(), []),
                           search_objective=(elite.search_objective, math.nan),
                           objective_abs_diff=math.inf, measures_max_abs_diff=math.inf)
    m = np.asarray(result.measures, dtype=np.float64)
    same_shape = m.shape == elite.measures.shape
    same_m = same_shape and bool(np.array_equal(m, elite.measures))
    same_s = math.isnan(elite.search_objective) or result.search_objective == elite.search_objective
    return ReplayCheck(
        ok=True, reason="",
        exact=bool(result.objective == elite.objective and same_m and same_s),
        objective=(elite.objective, float(result.objective)),
        measures=(elite.measures.tolist(), m.tolist()),
        search_objective=(elite.search_objective, float(result.search_objective)),
        objective_abs_diff=abs(float(result.objective) - elite.objective),
        measures_max_abs_diff=float(np.max(np.abs(m - elite.measures))) if same_shape
        else math.inf,
    )


def replay_title(cfg: DictConfig, run_id: str, elite: Elite, domain: Domain) -> str:
    """The title of an elite's figures: run, pick, cell, objective with its unit, measures."""
    meas = ", ".join(f"{n} {v:.3g}" for n, v in zip(domain.measure_names, elite.measures))
    return (f"{cfg.algo.name} on {cfg.domain.name} (run {run_id[:8]}, seed {cfg.seed}) — "
            f"{elite.pick}: cell {elite.cell}, {domain.objective.axis_label} "
            f"{elite.objective:.3f}, {meas}")


def replay(cfg: DictConfig, *, client=None) -> ReplayOutcome:
    """Runs the replay described by a :class:`~sasgen.inspect.config.ReplayConfig`.

    Args:
        cfg: The replay settings.
        client: An ``MlflowClient`` (default: one for ``cfg.tracking_uri``).
    """
    from sasgen.domains import build_domain

    client = client or client_for(str(cfg.tracking_uri), must_exist=True)
    run_id = str(cfg.run_id)
    with tempfile.TemporaryDirectory(prefix="sasgen-replay-") as tmp:
        run_cfg = OmegaConf.load(download_artifact(client, run_id, "config/config.yaml", tmp))
        archive = pd.read_parquet(download_artifact(client, run_id,
                                                    "archive/final_archive.parquet", tmp))
    fa = run_cfg.domain.final_archive
    elite = pick_elite(archive, dims=list(fa.dims), ranges=[list(r) for r in fa.ranges],
                       cell=cfg.cell, measures=cfg.measures)
    domain = build_domain(run_cfg.domain)
    log.info("replaying %s of run %s: cell %s, seed %d", elite.pick, run_id, elite.cell, elite.seed)
    result = domain.evaluate(elite.solution, seed=elite.seed, record=True)
    check = check_replay(elite, result)
    outcome = domain.outcome(result)

    out = Path(cfg.out) if cfg.out else Path("reports") / "replay" / run_id / elite.pick
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    used_joints = None
    title = replay_title(run_cfg, run_id, elite, domain)
    if result.ok and result.trajectories:
        traj = result.trajectories
        if domain.has_hook("draw_topdown"):
            files.append(domain.draw_topdown(traj, out / "topdown.png", title=title,
                                             outcome=outcome.text))
        if cfg.gif.enabled and domain.has_hook("animate"):
            gif, used_joints = domain.animate(
                traj, out / "scene.gif", frames=int(cfg.gif.frames),
                fps=int(cfg.gif.fps), width=int(cfg.gif.width), height=int(cfg.gif.height),
                trail=int(cfg.gif.trail), title=f"{run_cfg.algo.name}/{run_cfg.domain.name} "
                f"{elite.pick}: {outcome.text}")
            files.append(gif)
        np.savez_compressed(out / "trajectory.npz",
                            **{k: np.asarray(v) for k, v in traj.items()})
        files.append(out / "trajectory.npz")
    report = {
        "run_id": run_id, "algo": str(run_cfg.algo.name), "domain": str(run_cfg.domain.name),
        "run_seed": int(run_cfg.seed), "pick": elite.pick, "cell": list(elite.cell),
        "index": elite.index, "eval_seed": elite.seed, "solution": elite.solution.tolist(),
        "measure_names": list(domain.measure_names),
        "check": dataclasses.asdict(check),
        "outcome": dataclasses.asdict(outcome),
        "joint_record": used_joints,
        "info": {k: v for k, v in (result.info or {}).items()
                 if isinstance(v, (int, float, str, bool, list))},
    }
    (out / "replay.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    files.append(out / "replay.json")
    artifact_path = None
    if cfg.log_to_mlflow:
        artifact_path = f"replay/{elite.pick}"
        for f in files:
            client.log_artifact(run_id, str(f), artifact_path)
    return ReplayOutcome(out=out, files=files, elite=elite, check=check,
                         used_joints=used_joints, artifact_path=artifact_path, outcome=outcome,
                         title=f"Outcome: {outcome.text}\n{title}")


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    ran = run_command(argv, schema=ReplayConfig, section="replay", doc=__doc__,
                      command="python -m sasgen.inspect.replay", build=replay,
                      errors=(UsageError, LookupError, FileNotFoundError), flags=("best",))
    if isinstance(ran, int):
        return ran
    cfg, outcome = ran
    c = outcome.check
    verdict = "EXACT" if c.exact else ("MISMATCH" if c.ok else f"FAILED ({c.reason})")
    print(f"replay {outcome.elite.pick} (cell {outcome.elite.cell}, eval seed "
          f"{outcome.elite.seed}): {verdict}")
    print(f"  objective archived {c.objective[0]!r} replayed {c.objective[1]!r}")
    print(f"  measures  archived {c.measures[0]} replayed {c.measures[1]}")
    if outcome.outcome is not None:
        print(f"  outcome   {outcome.outcome.text}")
    if outcome.used_joints is False:
        print("  note: no per-tick joint record (robot_q / q, (T, 6)); the GIF shows an EE marker")
    for f in outcome.files:
        print(f"  wrote {f}")
    if outcome.artifact_path:
        print(f"  logged to run {cfg.run_id} under {outcome.artifact_path}/")
    return 0 if c.exact else 1


if __name__ == "__main__":
    raise SystemExit(main())
