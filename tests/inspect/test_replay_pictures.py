"""Replay pictures: the outcome is stated (figure title, JSON), the GIF frames the whole arm and
labels the goals."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from report_support import compose_config

from sasgen.domains import ScenarioResult, build_domain
from sasgen.domains.tabletop import topdown as topdown_mod
from sasgen.domains.tabletop.animation import (
    SIDE_MARGIN,
    TEXT_BAND,
    Camera,
    SceneRenderer,
    fit_camera,
    frame_ticks,
    project_points,
    render_gif,
    scene_points,
)
from sasgen.domains.teleop import VIEW
from sasgen.inspect.config import ReplayConfig
from sasgen.inspect.replay import replay
from sasgen.report.config import parse_args
from sasgen.report.runs import client_for, download_artifact
from sasgen.viz.figures import FIGURE_DPI

W, H = 240, 180


@pytest.fixture(scope="module")
def teleop_episodes():
    """A reached and a timed-out teleop episode (recorded) with goals apart, from uniform
    scenarios."""
    domain = build_domain(compose_config(["domain=teleop"]).domain)
    rng = np.random.default_rng(0)
    found = {}
    for k in range(40):
        res = domain.evaluate(rng.uniform(-1, 1, domain.solution_dim), seed=k, record=True)
        if res.measures[0] < 0.1:  # goal distance: the labels' test wants them apart
            continue
        found.setdefault(domain.outcome(res).status, res)
        if len(found) == 2:
            break
    assert set(found) == {"reached_goal", "timed_out"}
    return found


def test_episode_outcome_of_teleop_and_collab(teleop_episodes):
    teleop = build_domain(compose_config(["domain=teleop"]).domain)
    reached = teleop_episodes["reached_goal"]
    o = teleop.outcome(reached)
    assert reached.info["reached_goal"] and o.time == reached.objective < 10.0
    assert o.text == f"reached the goal at {reached.objective:.2f} s"
    o = teleop.outcome(teleop_episodes["timed_out"])
    assert (o.status, o.time) == ("timed_out", 10.0)
    assert o.text == "timed out at 10 s: the robot never reached the goal"

    collab = build_domain(compose_config(["domain=collab1"]).domain)
    res = ScenarioResult(ok=True, objective=100.0, info={"time": 100.0, "timed_out": True})
    assert collab.outcome(res).status == "timed_out"
    # App. I objective 100 - T: the outcome reads the time itself
    res = ScenarioResult(ok=True, objective=57.5, info={"time": 42.5, "timed_out": False})
    assert collab.outcome(res).text == "both agents done at 42.50 s"
    res = ScenarioResult.failure("repair failed")
    assert collab.outcome(res).text == "simulation failed (repair failed)"


def _elites_by_outcome(store, tmp_path):
    """``{"timed_out": (run_id, cell), "reached_goal": (run_id, cell)}`` from the teleop runs."""
    client = client_for(store.uri)
    found = {}
    for (_, domain, _), run_id in sorted(store.runs.items()):
        if domain != "teleop":
            continue
        df = pd.read_parquet(download_artifact(client, run_id, "archive/final_archive.parquet",
                                               tmp_path / run_id))
        for status, rows in (("timed_out", df[df["objective"] >= 10.0]),
                             ("reached_goal", df[df["objective"] < 10.0])):
            if len(rows) and status not in found:
                cell = np.unravel_index(int(rows.iloc[0]["index"]), (25, 100))
                found[status] = (run_id, f"{cell[0]},{cell[1]}")
    return found


def test_replay_states_the_outcome_in_title_and_json(store, tmp_path, monkeypatch):
    found = _elites_by_outcome(store, tmp_path)
    assert set(found) == {"timed_out", "reached_goal"}
    titles = []
    orig = topdown_mod.save_figure
    monkeypatch.setattr(topdown_mod, "save_figure",
                        lambda fig, path, **kw: titles.append(fig.axes[0].get_title())
                        or orig(fig, path, **kw))
    for status, (run_id, cell) in found.items():
        cfg = parse_args(ReplayConfig, "replay", [
            f"run_id={run_id}", f"tracking_uri={store.uri}", f"out={tmp_path / status}",
            f"cell={cell}", "log_to_mlflow=false", "gif.enabled=false"])
        out = replay(cfg)
        assert out.check.exact
        info = json.loads((out.out / "replay.json").read_text())
        assert info["outcome"]["status"] == status and info["outcome"]["max_time"] == 10.0
        first_line = titles[-1].splitlines()[0]
        if status == "timed_out":
            assert info["outcome"]["time"] == 10.0
            assert first_line == "Outcome: timed out at 10 s: the robot never reached the goal"
        else:
            t = info["outcome"]["time"]
            assert t == out.elite.objective < 10.0
            assert first_line == f"Outcome: reached the goal at {t:.2f} s"
        assert out.title.splitlines()[0] == first_line
        assert "time to reach the goal (s; 10 = never reached)" in " ".join(titles[-1].split())
        with Image.open(out.out / "topdown.png") as im:
            assert min(im.info["dpi"]) >= FIGURE_DPI - 0.5


def _fitted(traj, frames):
    scene = SceneRenderer(goals=traj["goals"], waypoints=traj.get("waypoints"))
    try:
        ticks = frame_ticks(len(traj["t"]), frames)
        cam = fit_camera(Camera(**VIEW), scene_points(scene, traj, ticks),
                         width=W, height=H)
        corners = []
        for i in ticks:
            scene.set_q(traj["robot_q"][i])
            corners.append(scene.robot_corners())
    finally:
        scene.close()
    return cam, ticks, np.concatenate(corners)


def _frames(path):
    out = []
    with Image.open(path) as gif:
        for k in range(gif.n_frames):
            gif.seek(k)
            out.append(np.asarray(gif.convert("RGB"), dtype=np.int16))
    return out


@pytest.mark.parametrize("status", ["timed_out", "reached_goal"])
def test_gif_frames_the_whole_arm(teleop_episodes, tmp_path, status):
    traj = teleop_episodes[status].trajectories
    cam, _, corners = _fitted(traj, frames=4)
    uv, front = project_points(cam, corners, width=W, height=H)
    assert front.all()
    assert (uv[:, 0] >= SIDE_MARGIN).all() and (uv[:, 0] <= W - SIDE_MARGIN).all()
    assert (uv[:, 1] >= TEXT_BAND).all() and (uv[:, 1] <= H - TEXT_BAND).all()
    # The former fixed camera cut the top of the arm off (rows above the image).
    old_uv, _ = project_points(Camera(**VIEW), corners, width=W, height=H)
    assert old_uv[:, 1].min() < 0
    # The projection is the renderer's: the user's goal (red cube) is where it projects.
    path, used = render_gif(traj, tmp_path / "plain.gif", view=Camera(**VIEW), frames=4, width=W,
                            height=H, trail=0, goal_labels=[])
    assert used
    frame = _frames(path)[0]
    uv_goal, _ = project_points(cam, traj["goals"][:1], width=W, height=H)
    u, v = uv_goal[0]
    r, g, b = frame[int(round(v)), int(round(u))]
    assert r > 2 * g and r > 2 * b, (r, g, b)


def test_gif_labels_the_goals(teleop_episodes, tmp_path):
    traj = teleop_episodes["reached_goal"].trajectories
    plain, _ = render_gif(traj, tmp_path / "plain.gif", view=Camera(**VIEW), frames=3, width=W,
                          height=H, trail=0, goal_labels=[])
    labelled, _ = render_gif(traj, tmp_path / "labels.gif", view=Camera(**VIEW), frames=3,
                             width=W, height=H, trail=0)
    cam, _, _ = _fitted(traj, frames=3)
    goal_uv, _ = project_points(cam, traj["goals"], width=W, height=H)
    for a, b in zip(_frames(plain), _frames(labelled)):
        changed = np.abs(a - b).sum(axis=2) > 60
        # The text lines at the top and bottom are the same in both; only the GIF palettes
        # (adaptive, 128 colours) may map their anti-aliased pixels differently.
        changed[:TEXT_BAND] = changed[H - TEXT_BAND:] = False
        rows, cols = np.nonzero(changed)
        assert rows.size > 100  # two boxed labels of text
        # Every change is near a goal: the labels sit above their cubes.
        near = np.zeros_like(changed)
        for u, v in goal_uv:
            near[max(0, int(v) - 60):int(v) + 4, max(0, int(u) - 70):int(u) + 70] = True
        assert changed[~near].sum() == 0
        # Each goal has its label (changed pixels right above it).
        for u, v in goal_uv:
            box = changed[max(0, int(v) - 45):int(v), max(0, int(u) - 40):int(u) + 40]
            assert box.sum() > 20
