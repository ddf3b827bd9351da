"""Scenario explorer: one self-contained HTML page to browse a run's final archive.

    python -m sasgen.inspect.explore run_id=<id> [top=K] [blocks=true|false]
        [downsample_dims=[a,b]] [tracking.uri=sqlite:///mlflow.db] [out=reports/explore/<id>]
        [eval.kind=local|dask] [eval.n_workers=N] [gif.frames=24] [gif.width=320] ...

Fetches the run's composed config and final archive, picks the ``top`` highest-objective
elites and one elite per block of the domain's downsample grid (:mod:`sasgen.report.
explore_model`), re-simulates them from their stored evaluation seeds with the evaluator
(``eval.kind=dask`` replays and renders on Dask workers in parallel), checks that every replay
reproduces its archived objective and measures exactly (as ``sasgen.inspect.replay`` does),
renders each one's top-down figure and animation, and writes

- ``index.html``: the page (heatmap with the domain's measure names and the objective's
  meaning; hovering a cell shows its numbers, clicking it shows the elite's parameters,
  objective, measures, outcome, replay verdict, top-down figure and animation, or for a cell
  that was not pre-rendered, a copy-able replay command). Pictures are embedded as data URIs:
  the page needs no network and no other file;
- ``explorer.json``: the page model (everything but the pictures);

to ``out`` and as artifacts ``explorer/`` of the run, so that the MLflow UI's artifact viewer
shows the page. Exit status 0 when every replay was exact, 1 when one was not (mismatches are
marked on the page and counted), 2 on a usage error (unknown run id, ``top`` < 0, ...).
"""

from __future__ import annotations

import base64
import dataclasses
import io
import json
import logging
import tempfile
import time
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sasgen.inspect.config import ExploreConfig
from sasgen.inspect.explore_model import (
    Selection,
    block_dims,
    objective_label,
    outcome_lines,
    page_model,
    scenario_params,
    select_cells,
)
from sasgen.inspect.replay import check_replay, pick_elite, replay_title
from sasgen.report.config import UsageError, run_command
from sasgen.report.runs import client_for, download_artifact

__all__ = ["ExploreConfig", "ExploreOutcome", "build_explorer", "explore", "main",
           "render_scenario", "write_page"]

log = logging.getLogger("sasgen.report")

#: Artifact folder of the explorer in the explored run.
ARTIFACT_DIR = "explorer"
_TEMPLATE = "explorer.html"
_DATA_MARK = "/*__EXPLORER_DATA__*/null"
_IMAGES_MARK = "/*__EXPLORER_IMAGES__*/null"


@dataclasses.dataclass
class ExploreOutcome:
    """What :func:`explore` produced.

    Attributes:
        out: Output folder.
        page: The HTML page.
        model: The page model (:func:`~sasgen.inspect.explore_model.page_model`).
        files: Files written.
        artifact_path: Artifact folder in the run (None: not logged).
        seconds: Wall time of the whole build.
    """

    out: Path
    page: Path
    model: dict[str, Any]
    files: list[Path]
    artifact_path: str | None
    seconds: float

    @property
    def counts(self) -> dict[str, int]:
        """Rendered scenarios and their verdicts (``exact``, ``mismatch``, ``failed``)."""
        return self.model["counts"]


def _validate(cfg: DictConfig) -> None:
    checks = [("top", int(cfg.top) >= 0, "must be >= 0"),
              ("gif.frames", int(cfg.gif.frames) >= 1, "must be >= 1"),
              ("gif.fps", int(cfg.gif.fps) >= 1, "must be >= 1"),
              ("gif.width", int(cfg.gif.width) >= 16, "must be >= 16"),
              ("gif.height", int(cfg.gif.height) >= 16, "must be >= 16"),
              ("eval.kind", str(cfg.eval.kind) in ("local", "dask"),
               "must be one of ['local', 'dask']"),
              ("downsample_dims", all(int(d) >= 1 for d in cfg.downsample_dims),
               "entries must be >= 1")]
    for key, ok, msg in checks:
        if not ok:
            value = OmegaConf.select(cfg, key)
            raise UsageError(f"{key}: {msg}, got {value!r}")


def _png_bytes(path: Path, colors: int = 128) -> bytes:
    """A PNG re-encoded with a palette (the figures have few colours: about 3x smaller)."""
    from PIL import Image

    with Image.open(path) as im:
        buf = io.BytesIO()
        im.convert("RGB").quantize(colors=colors).save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def render_scenario(job: dict[str, Any]) -> dict[str, Any]:
    """Renders one replayed scenario with its domain's drawing hooks: the top-down figure and
    (optionally) the animation; a hook the domain lacks gives no picture.

    A plain module-level function of plain data, so that Dask can run it on a worker (the
    domain is built there once per process, :func:`sasgen.eval.worker.get_domain`).

    Args:
        job: ``domain`` (the plain domain config), ``trajectories``, ``title``, ``outcome``,
            ``gif`` (a dict of :class:`~sasgen.inspect.config.GifConfig` fields) and
            ``gif_title``.

    Returns:
        ``{"topdown": PNG bytes or None, "gif": GIF bytes or None, "used_joints": bool or
        None, "seconds": float}``.
    """
    from sasgen.eval.worker import get_domain

    start = time.perf_counter()
    domain = get_domain(job["domain"])
    gif_cfg = job["gif"]
    out: dict[str, Any] = {"topdown": None, "gif": None, "used_joints": None}
    with tempfile.TemporaryDirectory(prefix="sasgen-explore-") as tmp:
        if domain.has_hook("draw_topdown"):
            png = domain.draw_topdown(job["trajectories"], Path(tmp) / "topdown.png",
                                      title=job["title"], outcome=job["outcome"])
            out["topdown"] = _png_bytes(png)
        if gif_cfg["enabled"] and domain.has_hook("animate"):
            gif, used = domain.animate(
                job["trajectories"], Path(tmp) / "scene.gif",
                frames=int(gif_cfg["frames"]), fps=int(gif_cfg["fps"]),
                width=int(gif_cfg["width"]), height=int(gif_cfg["height"]),
                trail=int(gif_cfg["trail"]), title=job["gif_title"])
            out["gif"] = gif.read_bytes()
            out["used_joints"] = None if used is None else bool(used)
    out["seconds"] = time.perf_counter() - start
    return out


def _render_all(evaluator: Any, jobs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Renders on the evaluator's Dask cluster when it has one, else one after another here."""
    if not jobs:
        return []
    client = getattr(evaluator, "client", None)
    if client is not None:
        # Scattered first: the recorded trajectories travel as data, not inside the task graph.
        return client.gather(client.map(render_scenario, client.scatter(jobs), pure=False))
    return [render_scenario(j) for j in jobs]


def _info_table(info: dict[str, Any]) -> dict[str, Any]:
    keep = {}
    for k, v in sorted((info or {}).items()):
        if isinstance(v, (bool, int, float, str)) or (
                isinstance(v, list) and len(v) <= 8
                and all(isinstance(x, (bool, int, float, str)) for x in v)):
            keep[k] = v
    return keep


def _data_uri(mime: str, data: bytes) -> str:
    return f"data:{mime};base64," + base64.b64encode(data).decode("ascii")


def build_explorer(
    run_cfg: DictConfig,
    archive: pd.DataFrame,
    *,
    cfg: DictConfig,
    run: dict[str, Any],
) -> tuple[dict[str, Any], dict[str, str]]:
    """Selects, replays, checks and renders the elites of one final archive.

    Args:
        run_cfg: The run's composed config (``config/config.yaml``).
        archive: Its final archive.
        cfg: The explorer settings (:class:`ExploreConfig`).
        run: Run facts for the page header (``run_id``, ``algo``, ``domain``, ``seed``, ...).

    Returns:
        ``(model, images)``: the page model and the page's image table (key -> data URI).
    """
    from sasgen.domains import build_domain
    from sasgen.eval import build_evaluator

    fa = run_cfg.domain.final_archive
    dims, ranges = [int(d) for d in fa.dims], [[float(v) for v in r] for r in fa.ranges]
    domain = build_domain(run_cfg.domain)
    domain_cfg = OmegaConf.to_container(run_cfg.domain, resolve=True, enum_to_str=True)
    ddims = None
    if cfg.blocks:
        source = list(cfg.downsample_dims) or list(run_cfg.domain.downsample_dims)
        try:
            ddims = block_dims(source, dims)
        except ValueError as exc:
            raise UsageError(f"downsample_dims: {exc}") from exc
    selections: list[Selection] = select_cells(archive, dims=dims, top=int(cfg.top),
                                               downsample_dims=ddims)
    elites = [pick_elite(archive, dims=dims, ranges=ranges, cell=",".join(map(str, s.cell)))
              for s in selections]
    log.info("explorer of run %s: replaying %d elites (%d top, %s blocks) on eval.kind=%s",
             run["run_id"], len(elites), int(cfg.top), "x".join(map(str, ddims or ())) or "no",
             cfg.eval.kind)
    t0 = time.perf_counter()
    scenarios: dict[int, dict[str, Any]] = {}
    images: dict[str, str] = {}
    evaluator = build_evaluator(cfg.eval, run_cfg.domain)
    try:
        if elites:
            results = evaluator.evaluate(np.stack([e.solution for e in elites]),
                                         np.array([e.seed for e in elites], dtype=np.int64),
                                         record=True)
        else:
            results = []
        t_replay = time.perf_counter() - t0
        gif = OmegaConf.to_container(cfg.gif)
        jobs, owners = [], []
        drawable = domain.has_hook("draw_topdown") or domain.has_hook("animate")
        for e, res in zip(elites, results):
            if res.ok and res.trajectories and drawable:
                jobs.append({
                    "domain": domain_cfg, "trajectories": res.trajectories,
                    "title": replay_title(run_cfg, run["run_id"], e, domain),
                    "outcome": domain.outcome(res).text,
                    "gif": gif, "gif_title": f"{run['algo']}/{run['domain']} cell "
                                             f"{e.cell} obj {e.objective:.2f}"})
                owners.append(e.index)
        rendered = dict(zip(owners, _render_all(evaluator, jobs)))
    finally:
        evaluator.close()
    t_render = time.perf_counter() - t0 - t_replay
    for sel, e, res in zip(selections, elites, results):
        check = check_replay(e, res)
        verdict = "exact" if check.exact else ("mismatch" if check.ok else "failed")
        if verdict != "exact":
            log.warning("cell %s: replay %s (objective archived %r replayed %r, measures "
                        "archived %s replayed %s)", e.cell, verdict.upper(), *check.objective,
                        *check.measures)
        pics = rendered.get(e.index) or {}
        keys = {}
        for name, mime in (("topdown", "image/png"), ("gif", "image/gif")):
            if pics.get(name):
                key = f"{name}_{e.index}"
                images[key] = _data_uri(mime, pics[name])
                keys[name] = key
        scenarios[e.index] = {
            "cell": list(e.cell), "reasons": list(sel.reasons), "eval_seed": e.seed,
            "params": scenario_params(domain.theta, e.solution,
                                      res.scenario if res.ok else None),
            "outcome": outcome_lines(domain.outcome(res)),
            "verdict": verdict, "check": dataclasses.asdict(check),
            "images": keys, "used_joints": pics.get("used_joints"),
            "info": _info_table(res.info), "render_s": pics.get("seconds"),
        }
    objective = objective_label(domain.objective)
    run = dict(run, replay_s=round(t_replay, 2), render_s=round(t_render, 2),
               eval_kind=str(cfg.eval.kind), top=int(cfg.top),
               downsample_dims=list(ddims) if ddims else None)
    model = page_model(archive, run=run, dims=dims, ranges=ranges,
                       measure_names=list(domain.measure_names),
                       measure_labels=[m.axis_label for m in domain.measures], objective=objective,
                       objective_range=list(domain.objective_range), selections=selections,
                       scenarios=scenarios, tracking_uri=str(cfg.tracking_uri))
    return model, images


def _script_json(obj: Any) -> str:
    """JSON safe inside a ``<script>`` element (no ``</script>``, no ``<!--``)."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace(
        "<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def write_page(model: dict[str, Any], images: dict[str, str], path: str | Path) -> Path:
    """Writes the explorer page: the template with the model and the pictures embedded."""
    template = resources.files("sasgen.inspect").joinpath("templates", _TEMPLATE).read_text()
    for mark in (_DATA_MARK, _IMAGES_MARK):
        if template.count(mark) != 1:
            raise RuntimeError(f"explorer template must hold {mark!r} exactly once")
    html = template.replace(_DATA_MARK, _script_json(model)).replace(
        _IMAGES_MARK, _script_json(images))
    path = Path(path)
    path.write_text(html, encoding="utf-8")
    return path


def _run_facts(client, run_id: str, uri: str) -> dict[str, Any]:
    try:
        run = client.get_run(run_id)
    except Exception as exc:  # noqa: BLE001 - MLflow raises several types for an unknown id
        raise UsageError(f"run_id: no run {run_id!r} in {uri} "
                         f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
                         ) from exc
    tags, metrics = run.data.tags, run.data.metrics
    try:
        experiment = client.get_experiment(run.info.experiment_id).name
    except Exception:  # noqa: BLE001 - cosmetic
        experiment = run.info.experiment_id
    return {"run_id": run_id, "run_name": run.info.run_name or "", "experiment": experiment,
            "algo": tags.get("algo", "?"), "domain": tags.get("domain", "?"),
            "status": run.info.status,
            "evaluations": metrics.get("evals/total"), "qd_score": metrics.get("archive/qd_score"),
            "tracking_uri": uri}


def explore(cfg: DictConfig, *, client=None) -> ExploreOutcome:
    """Builds the explorer described by an :class:`ExploreConfig`.

    Args:
        cfg: The explorer settings.
        client: An ``MlflowClient`` (default: one for ``cfg.tracking_uri``).

    Raises:
        UsageError: On a bad setting or an unknown run id.
        FileNotFoundError: When the run lacks its config or final archive artifact.
    """
    start = time.perf_counter()
    _validate(cfg)
    uri = str(cfg.tracking_uri)
    client = client or client_for(uri, must_exist=True)
    run_id = str(cfg.run_id)
    run = _run_facts(client, run_id, uri)
    with tempfile.TemporaryDirectory(prefix="sasgen-explore-") as tmp:
        run_cfg = OmegaConf.load(download_artifact(client, run_id, "config/config.yaml", tmp))
        archive = pd.read_parquet(download_artifact(client, run_id,
                                                    "archive/final_archive.parquet", tmp))
    run.update(seed=int(run_cfg.seed), domain=str(run_cfg.domain.name),
               algo=str(run_cfg.algo.name),
               domain_label=str(run_cfg.domain.get("label") or run_cfg.domain.name))
    model, images = build_explorer(run_cfg, archive, cfg=cfg, run=run)
    model["run"]["build_s"] = round(time.perf_counter() - start, 2)
    out = Path(cfg.out) if cfg.out else Path("reports") / "explore" / run_id
    out.mkdir(parents=True, exist_ok=True)
    page = write_page(model, images, out / "index.html")
    data = out / "explorer.json"
    data.write_text(json.dumps(model, indent=1, allow_nan=False) + "\n")
    files = [page, data]
    artifact_path = None
    if cfg.log_to_mlflow:
        for f in files:
            client.log_artifact(run_id, str(f), ARTIFACT_DIR)
        artifact_path = ARTIFACT_DIR
    return ExploreOutcome(out=out, page=page, model=model, files=files,
                          artifact_path=artifact_path, seconds=time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    ran = run_command(argv, schema=ExploreConfig, section="explore", doc=__doc__,
                      command="python -m sasgen.inspect.explore", build=explore,
                      errors=(UsageError, LookupError, FileNotFoundError))
    if isinstance(ran, int):
        return ran
    cfg, outcome = ran
    c = outcome.counts
    m = outcome.model
    print(f"explorer of run {cfg.run_id} ({m['run']['algo']} on {m['run']['domain']}): "
          f"{m['archive']['elites']} elites, {c['rendered']} rendered in "
          f"{outcome.seconds:.1f} s (replays {m['run']['replay_s']:.1f} s, pictures "
          f"{m['run']['render_s']:.1f} s)")
    for f in outcome.files:
        print(f"  wrote {f}")
    if outcome.artifact_path:
        print(f"  logged to run {cfg.run_id} under {outcome.artifact_path}/")
    print(f"replays: {c['exact']} exact, {c['mismatch']} mismatched, {c['failed']} failed "
          f"(of {c['rendered']})")
    return 0 if c["exact"] == c["rendered"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
