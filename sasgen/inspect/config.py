"""Typed settings of the inspect commands (``python -m sasgen.inspect.replay``,
``python -m sasgen.inspect.explore``).

The commands take the same Hydra-style ``key=value`` arguments as the report commands and
share their parser (:func:`sasgen.report.config.parse_args`): each schema below holds its
command's defaults, the command's section of ``conf/report.yaml`` (``replay``, ``explore``;
site overrides, empty as shipped) and then the arguments are merged on top, and a mistyped key
or a wrong-typed value fails with a message naming the key.
"""

from __future__ import annotations

import dataclasses
from typing import List

from sasgen.config import EvalConfig

__all__ = ["ExploreConfig", "GifConfig", "ReplayConfig"]


@dataclasses.dataclass
class GifConfig:
    """PyBullet TinyRenderer animation of a replay.

    Attributes:
        enabled: Render the GIF at all.
        frames: Frames sampled uniformly over the episode (plus the last tick).
        fps: Playback frame rate.
        width: Image width in pixels.
        height: Image height in pixels.
        trail: EE trail markers shown in the scene.
    """

    enabled: bool = True
    frames: int = 60
    fps: int = 10
    width: int = 480
    height: int = 360
    trail: int = 40


@dataclasses.dataclass
class ReplayConfig:
    """``python -m sasgen.inspect.replay``: re-simulate and render one archived elite.

    Attributes:
        run_id: MLflow run id of the run whose final archive holds the elite.
        tracking_uri: MLflow tracking URI.
        out: Output folder (default ``reports/replay/<run_id>/<pick>``).
        best: Pick the elite with the best objective (the default when nothing else is given).
        cell: Pick the elite of this final-archive cell, ``"i,j"`` (grid indices).
        measures: Pick the elite nearest to this measure vector, ``"m1,m2"`` (distance in units
            of each measure's archive range).
        log_to_mlflow: Log the figures under ``replay/`` of the replayed run.
        gif: The animation settings.
    """

    run_id: str = "???"
    tracking_uri: str = "sqlite:///mlflow.db"
    out: str | None = None
    best: bool = False
    cell: str | None = None
    measures: str | None = None
    log_to_mlflow: bool = True
    gif: GifConfig = dataclasses.field(default_factory=GifConfig)


def _explore_gif() -> GifConfig:
    return GifConfig(frames=24, fps=8, width=320, height=240, trail=30)


def _explore_eval() -> EvalConfig:
    return EvalConfig(kind="local", chunk_size=1)


@dataclasses.dataclass
class ExploreConfig:
    """``python -m sasgen.inspect.explore``: the scenario explorer of one run.

    Attributes:
        run_id: MLflow run id of the run whose final archive is explored.
        tracking_uri: MLflow tracking URI.
        out: Output folder (default ``reports/explore/<run_id>``).
        top: Pre-render this many highest-objective (most challenging) elites (>= 0).
        blocks: Also pre-render one elite (the highest objective) per downsample block.
        downsample_dims: The downsample grid over the final archive (empty: the leading
            entries of the domain's ``downsample_dims``).
        log_to_mlflow: Log the page under ``explorer/`` of the run.
        eval: Where the replays and renderings run (``kind=local`` or ``dask``).
        gif: The animation settings (``enabled=false``: no animations).
    """

    run_id: str = "???"
    tracking_uri: str = "sqlite:///mlflow.db"
    out: str | None = None
    top: int = 10
    blocks: bool = True
    downsample_dims: List[int] = dataclasses.field(default_factory=list)
    log_to_mlflow: bool = True
    eval: EvalConfig = dataclasses.field(default_factory=_explore_eval)
    gif: GifConfig = dataclasses.field(default_factory=_explore_gif)
