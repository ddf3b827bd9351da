"""Scenario replay: stored elites re-simulate exactly; figures, GIF and artifacts are written."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from report_support import png_is_nontrivial

from sasgen.inspect.config import ReplayConfig
from sasgen.inspect.replay import main, pick_elite, replay
from sasgen.report.config import UsageError, parse_args
from sasgen.report.runs import client_for, download_artifact

SMALL_GIF = ["gif.frames=6", "gif.width=160", "gif.height=120", "gif.trail=5"]


def _cfg(store, run_id, out, *extra):
    return parse_args(ReplayConfig, "replay", [f"run_id={run_id}", f"tracking_uri={store.uri}",
                                               f"out={out}", *SMALL_GIF, *extra],
                      flags=("best",))


def _archive(store, run_id, tmp_path) -> pd.DataFrame:
    client = client_for(store.uri)
    return pd.read_parquet(download_artifact(client, run_id, "archive/final_archive.parquet",
                                             tmp_path / "arch"))


def test_teleop_best_elite_replays_exactly(store, tmp_path):
    run_id = store.runs[("random", "teleop", 1)]
    outcome = replay(_cfg(store, run_id, tmp_path / "best", "best"))
    archive = _archive(store, run_id, tmp_path)
    best = archive.loc[archive["objective"].idxmax()]
    c = outcome.check
    assert c.ok and c.exact, c
    assert c.objective == (best["objective"], best["objective"])
    assert c.measures[1] == [best["measures_0"], best["measures_1"]]
    assert outcome.used_joints is True  # teleop records robot_q (T, 6)
    top = outcome.out / "topdown.png"
    assert png_is_nontrivial(top)
    with Image.open(outcome.out / "scene.gif") as gif:
        assert gif.n_frames >= 2 and gif.size == (160, 120)
    info = json.loads((outcome.out / "replay.json").read_text())
    assert info["check"]["exact"] and info["pick"] == "best" and info["eval_seed"] == best["seed"]
    traj = np.load(outcome.out / "trajectory.npz")
    assert traj["robot_ee"].shape[1] == 3 and traj["robot_q"].shape == (len(traj["t"]), 6)
    client = client_for(store.uri)
    logged = {f.path for f in client.list_artifacts(run_id, "replay/best")}
    assert {"replay/best/topdown.png", "replay/best/scene.gif", "replay/best/replay.json"} <= logged


def test_cell_and_measure_queries_replay_exactly(store, tmp_path):
    run_id = store.runs[("cma_mae", "teleop", 2)]
    archive = _archive(store, run_id, tmp_path)
    row = archive.iloc[len(archive) // 2]
    i, j = np.unravel_index(int(row["index"]), (25, 100))
    out = replay(_cfg(store, run_id, tmp_path / "cell", f"cell={i},{j}", "log_to_mlflow=false",
                      "gif.enabled=false"))
    assert out.elite.cell == (i, j) and out.elite.objective == row["objective"]
    assert out.check.exact and out.artifact_path is None
    assert not (tmp_path / "cell" / "scene.gif").exists()
    query = f"{row['measures_0']},{row['measures_1']}"
    out = replay(_cfg(store, run_id, tmp_path / "meas", f"measures={query}",
                      "log_to_mlflow=false", "gif.enabled=false"))
    assert out.elite.index == row["index"] and out.check.exact


def test_cli_exit_codes(store, tmp_path, capsys):
    run_id = store.runs[("random", "teleop", 2)]
    common = [f"run_id={run_id}", f"tracking_uri={store.uri}", "log_to_mlflow=false",
              "gif.enabled=false"]
    assert main(common + [f"out={tmp_path / 'a'}"]) == 0
    assert "EXACT" in capsys.readouterr().out
    assert main(common + ["cell=99,0"]) == 2  # outside the 25 x 100 grid
    assert main(common + ["cell=1,2", "measures=0.1,0.1"]) == 2
    assert main(["run_id=0000", f"tracking_uri={store.uri}"]) == 2  # no such run


def _frame(objective, m0, m1, index, seed=7):
    return {"solution_0": 0.1 * index, "solution_1": 0.2, "objective": objective,
            "measures_0": m0, "measures_1": m1, "threshold": 0.0, "seed": seed,
            "search_objective": objective, "index": index}


def test_pick_elite_rules():
    df = pd.DataFrame([_frame(3.0, 0.05, 0.5, 1 * 10 + 2), _frame(9.0, 0.9, 0.1, 9 * 10 + 0),
                       _frame(9.0, 0.5, 0.5, 5 * 10 + 5)])
    dims, ranges = (10, 10), ((0.0, 1.0), (0.0, 1.0))
    best = pick_elite(df, dims=dims, ranges=ranges)
    assert (best.pick, best.cell, best.objective, best.seed) == ("best", (9, 0), 9.0, 7)
    assert best.solution.tolist() == [pytest.approx(0.1 * 90), 0.2]  # solution_0 = 0.1 index
    cell = pick_elite(df, dims=dims, ranges=ranges, cell="5,5")
    assert cell.pick == "cell_5_5" and cell.row == 2
    with pytest.raises(LookupError, match="nearest occupied"):
        pick_elite(df, dims=dims, ranges=ranges, cell="0,0")
    with pytest.raises(UsageError):
        pick_elite(df, dims=dims, ranges=ranges, cell="1")
    near = pick_elite(df, dims=dims, ranges=ranges, measures="0.1,0.45")
    assert near.row == 0 and near.pick == "measures_0.1_0.45"
    # Distances are in units of each measure's range: measure 0 spans 100, measure 1 spans 1.
    near = pick_elite(df, dims=dims, ranges=((0.0, 100.0), (0.0, 1.0)), measures="0.9,0.5")
    assert near.row in (0, 2)
    with pytest.raises(LookupError, match="empty"):
        pick_elite(df.iloc[:0], dims=dims, ranges=ranges)


def test_gif_without_joint_record_falls_back_to_an_ee_marker(tmp_path):
    from sasgen.domains.tabletop.animation import Camera, render_gif
    from sasgen.domains.teleop import VIEW

    t = np.arange(1, 11) * 0.025
    traj = {"t": t, "robot_ee": np.column_stack([np.linspace(0.3, 0.6, 10),
                                                 np.zeros(10), np.full(10, 0.96)]),
            "goals": np.array([[0.6, 0.0, 0.96], [0.6, 0.1, 0.96]])}
    path, used = render_gif(traj, tmp_path / "x.gif", view=Camera(**VIEW), frames=3, width=96,
                            height=72, trail=2)
    assert not used
    with Image.open(path) as gif:
        assert gif.n_frames == 3


def test_collab_elite_replays_exactly(store, tmp_path):
    outcome = replay(_cfg(store, store.collab_run, tmp_path / "collab", "best"))
    assert outcome.check.ok, outcome.check.reason
    assert outcome.check.exact, outcome.check
    assert outcome.used_joints is True
    traj = np.load(outcome.out / "trajectory.npz")
    assert traj["human"].shape == traj["robot_ee"].shape and traj["goals"].shape == (3, 3)
    assert png_is_nontrivial(outcome.out / "topdown.png")
