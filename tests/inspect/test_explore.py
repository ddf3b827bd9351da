"""Scenario explorer: the page model (which cells are rendered, what each carries) and the build."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from report_support import REPORT_EXPERIMENT
from support import compose_config

from sasgen.domains import ScenarioResult, build_domain
from sasgen.inspect.explore import ExploreConfig, build_explorer, explore, main
from sasgen.inspect.explore_model import (
    Selection,
    block_dims,
    objective_label,
    outcome_lines,
    page_model,
    replay_command,
    scenario_params,
    select_cells,
)
from sasgen.report.build import build_report
from sasgen.report.config import ReportConfig, UsageError, parse_args
from sasgen.report.runs import client_for, download_artifact


def _domain(name: str):
    return build_domain(compose_config([f"domain={name}"]).domain)

SMALL = ["gif.frames=4", "gif.width=96", "gif.height=72", "gif.trail=4"]


def _archive(cells: dict[tuple[int, int], float], dims=(4, 6)) -> pd.DataFrame:
    """A synthetic final archive: one elite per given cell with the given objective."""
    rows = []
    for (i, j), obj in cells.items():
        row = {"index": int(np.ravel_multi_index((i, j), dims)), "objective": obj,
               "measures_0": i + 0.5, "measures_1": j + 0.25, "seed": 100 + i * 10 + j}
        row.update({f"solution_{k}": float(k) for k in range(3)})
        rows.append(row)
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------- page model

def test_top_elites_then_one_best_elite_per_block():
    # 4 x 6 grid, downsample 2 x 3: blocks of 2 x 2 cells.
    arch = _archive({(0, 0): 3.0, (1, 1): 7.0, (0, 1): 7.0, (2, 0): 1.0, (3, 5): 9.0,
                     (2, 4): 2.0, (3, 4): 5.0})
    sel = select_cells(arch, dims=(4, 6), top=2, downsample_dims=(2, 3))
    got = [(s.cell, s.reasons) for s in sel]
    # Top 2: 9.0 at (3,5), then the 7.0 tie goes to the lower flat index: (0,1) (1) < (1,1) (7).
    assert got[0] == ((3, 5), ("top 1", "block 1,2"))
    assert got[1] == ((0, 1), ("top 2", "block 0,0"))
    # Then the best elite of every occupied block in row-major block order; (1,1) loses the
    # 7.0 tie of block (0,0), block (1,0) holds only (2,0); empty blocks are skipped.
    assert got[2:] == [((2, 0), ("block 1,0",))]
    assert len({s.index for s in sel}) == len(sel)
    assert all(s.index == np.ravel_multi_index(s.cell, (4, 6)) for s in sel)
    assert arch.iloc[sel[0].row]["objective"] == 9.0


def test_selection_options():
    arch = _archive({(0, 0): 3.0, (3, 5): 9.0, (2, 4): 2.0})
    assert [s.cell for s in select_cells(arch, dims=(4, 6), top=0, downsample_dims=(1, 1))] \
        == [(3, 5)]
    assert [s.reasons for s in select_cells(arch, dims=(4, 6), top=5, downsample_dims=None)] \
        == [("top 1",), ("top 2",), ("top 3",)]
    assert select_cells(arch.iloc[:0], dims=(4, 6), top=3, downsample_dims=(2, 3)) == []
    with pytest.raises(ValueError, match="top must be >= 0"):
        select_cells(arch, dims=(4, 6), top=-1, downsample_dims=None)


def test_block_dims_of_the_domains():
    assert block_dims([5, 20], [25, 100]) == (5, 20)                 # teleop
    assert block_dims([9, 13, 1, 1, 1], [27, 65]) == (9, 13)         # collab1: 5-D search archive
    with pytest.raises(ValueError, match="one entry per final"):
        block_dims([5], [25, 100])
    with pytest.raises(ValueError, match=">= 1"):
        block_dims([0, 3], [4, 6])


def test_page_model_cells_and_scenarios():
    arch = _archive({(0, 0): 3.0, (3, 5): 9.0, (2, 4): math.nan})
    sel = [Selection(row=1, index=23, cell=(3, 5), reasons=("top 1",))]
    scen = {23: {"verdict": "mismatch", "check": {"objective": [9.0, 9.5],
                                                   "search_objective": [math.nan, math.nan]},
                 "images": {"topdown": "topdown_23"}}}
    model = page_model(arch, run={"run_id": "abc123", "algo": "random", "domain": "teleop"},
                       dims=(4, 6), ranges=[(0, 4), (0, 6)],
                       measure_names=["goal_distance", "variation"],
                       measure_labels=[m.axis_label for m in _domain("teleop").measures],
                       objective=objective_label(_domain("teleop").objective),
                       objective_range=(0.0, 10.0), selections=sel, scenarios=scen,
                       tracking_uri="sqlite:////tmp/x.db")
    json.dumps(model, allow_nan=False)  # strict JSON: the nan became null
    cells = {tuple(c["cell"]): c for c in model["cells"]}
    assert set(cells) == {(0, 0), (3, 5), (2, 4)}
    top = cells[(3, 5)]
    assert top["rendered"] and top["reasons"] == ["top 1"] and top["index"] == 23
    assert top["objective"] == 9.0 and top["measures"] == [3.5, 5.25] and top["seed"] == 135
    assert top["replay"] == ("python -m sasgen.inspect.replay run_id=abc123 cell=3,5 "
                             "tracking.uri=sqlite:////tmp/x.db")
    assert not cells[(0, 0)]["rendered"] and cells[(0, 0)]["reasons"] == []
    assert cells[(2, 4)]["objective"] is None
    # Colours on the objective range: 9 of 10 is near magma's light end, 3 darker.
    assert top["color"] != cells[(0, 0)]["color"] and top["color"].startswith("#")
    assert model["scenarios"]["23"]["check"]["search_objective"] == [None, None]
    assert model["order"] == [23]
    assert model["counts"] == {"rendered": 1, "exact": 0, "mismatch": 1, "failed": 0}
    a = model["archive"]
    assert a["elites"] == 3 and a["cells"] == 24 and a["coverage"] == pytest.approx(3 / 24)
    assert a["measure_labels"][0] == "goal_distance: goal distance (m)"
    assert a["objective"]["unit"] == "s" and "time-out" in a["objective"]["meaning"]


def test_replay_command_default_store_is_implicit():
    assert replay_command("r1", (2, 19)) == "python -m sasgen.inspect.replay run_id=r1 cell=2,19"
    assert replay_command("r1", (2, 19), tracking_uri="sqlite:///mlflow.db").endswith("cell=2,19")


def test_scenario_params_by_domain():
    """θ's names and units are the domain's (:attr:`Domain.theta`); unused entries left out."""
    teleop = scenario_params(_domain("teleop").theta, np.arange(9) / 10, np.arange(9) / 20)
    assert [p["name"] for p in teleop[:4]] == ["G1 (user goal) x", "G1 (user goal) y",
                                               "G2 (distractor) x", "G2 (distractor) y"]
    assert teleop[8] == {"name": "waypoint 5 y offset", "unit": "m", "raw": 0.8,
                         "simulated": 0.4}
    collab = scenario_params(_domain("collab1").theta, np.arange(9, dtype=float))
    assert [(p["name"], p["raw"]) for p in collab] == [
        ("goal 1 x", 1), ("goal 1 y", 2), ("goal 2 x", 4), ("goal 2 y", 5), ("goal 3 x", 7),
        ("goal 3 y", 8)]                                   # dead entries 0, 3, 6 left out
    assert all(p["simulated"] is None for p in collab)
    human = scenario_params(_domain("collab1_human").theta, np.arange(11, dtype=float))
    assert [p["name"] for p in human[-2:]] == ["human inverse temperature (log10)",
                                               "human velocity coefficient"]
    assert human[-1]["raw"] == 10


def test_outcome_lines():
    """The explorer's outcome lines are the domain's :meth:`Domain.outcome`: headline, details."""
    teleop = _domain("teleop")
    ok = ScenarioResult(ok=True, objective=4.875,
                        info={"reached_goal": True, "final_belief_goal0": 0.9})
    assert outcome_lines(teleop.outcome(ok)) == ["reached the goal at 4.88 s",
                                                 "final belief in the user's goal: 0.900"]
    late = ScenarioResult(ok=True, objective=10.0, info={"reached_goal": False})
    assert outcome_lines(teleop.outcome(late))[0].startswith("timed out at 10 s")
    collab = _domain("collab1")
    res = ScenarioResult(ok=True, objective=100.0,
                         info={"time": 100.0, "timed_out": True, "replans_self_collision": 2,
                               "replans_joint_limit": 0, "human_wait_time": 1.5,
                               "robot_wait_time": 0.25, "robot_goal_order": [1, 0, 2]})
    lines = outcome_lines(collab.outcome(res))
    assert lines[0] == "timed out at 100 s: the goals were not all done"
    assert "robot self-collision: 2 replan(s)" in lines
    assert "waiting: human 1.50 s, robot 0.25 s" in lines
    assert "robot goal order: G2 → G1 → G3" in lines
    failed = ScenarioResult.failure("repair failed: x")
    assert outcome_lines(collab.outcome(failed)) == [
        "replay failed: simulation failed (repair failed: x)"]
    high = build_domain(compose_config(["domain=collab1", "domain.objective=team_performance"])
                        .domain)
    assert "team performance" in objective_label(high.objective)["label"]


# ---------------------------------------------------------------------------------- the build

def _cfg(store, run_id, out, *extra):
    return parse_args(ExploreConfig, "explore", [f"run_id={run_id}", f"tracking_uri={store.uri}",
                                                 f"out={out}", *SMALL, *extra])


def _final_archive(store, run_id, tmp_path) -> pd.DataFrame:
    return pd.read_parquet(download_artifact(client_for(store.uri), run_id,
                                             "archive/final_archive.parquet", tmp_path / "a"))


def test_explore_replays_renders_and_logs(store, tmp_path):
    run_id = store.runs[("random", "teleop", 1)]
    outcome = explore(_cfg(store, run_id, tmp_path / "ex", "top=2", "downsample_dims=[1,2]"))
    archive = _final_archive(store, run_id, tmp_path)
    expect = select_cells(archive, dims=(25, 100), top=2, downsample_dims=(1, 2))
    m = outcome.model
    assert m["order"] == [s.index for s in expect] and 2 <= len(expect) <= 4
    assert outcome.counts == {"rendered": len(expect), "exact": len(expect), "mismatch": 0,
                              "failed": 0}
    assert len(m["cells"]) == len(archive)
    for s in expect:
        scen = m["scenarios"][str(s.index)]
        row = archive.iloc[s.row]
        assert scen["verdict"] == "exact" and scen["cell"] == list(s.cell)
        assert scen["check"]["objective"] == [row["objective"], row["objective"]]
        assert scen["check"]["measures"][1] == [row["measures_0"], row["measures_1"]]
        assert scen["eval_seed"] == row["seed"]
        assert set(scen["images"]) == {"topdown", "gif"} and scen["used_joints"] is True
        assert scen["params"][0]["name"] == "G1 (user goal) x"
        assert scen["params"][0]["raw"] == row["solution_0"]
        reached = scen["info"]["reached_goal"]
        assert scen["outcome"][0].startswith("reached" if reached else "timed out")
    html = outcome.page.read_text()
    # Nothing to fetch: no external src / href / url() (the SVG namespace is a name only).
    assert re.search(r"(src|href)\s*=\s*[\"']?(https?:|//)", html) is None
    assert "url(http" not in html and "@import" not in html
    assert html.count("data:image/gif;base64,") == len(expect)
    assert html.count("data:image/png;base64,") == len(expect)
    assert json.loads((outcome.out / "explorer.json").read_text())["counts"] == outcome.counts
    logged = {f.path for f in client_for(store.uri).list_artifacts(run_id, "explorer")}
    assert logged == {"explorer/index.html", "explorer/explorer.json"}


def test_a_mismatch_is_marked_and_counted(store, tmp_path):
    """An archived objective that the replay does not reproduce is a counted mismatch."""
    run_id = store.runs[("cma_mae", "teleop", 1)]
    client = client_for(store.uri)
    run_cfg = OmegaConf.load(download_artifact(client, run_id, "config/config.yaml", tmp_path))
    archive = _final_archive(store, run_id, tmp_path)
    top = select_cells(archive, dims=(25, 100), top=1, downsample_dims=None)[0]
    tampered = archive.copy()
    tampered.loc[top.row, "objective"] = archive.loc[top.row, "objective"] + 1e-9
    cfg = _cfg(store, run_id, tmp_path / "mm", "top=2", "blocks=false", "gif.enabled=false")
    model, images = build_explorer(run_cfg, tampered, cfg=cfg,
                                   run={"run_id": run_id, "algo": "cma_mae", "domain": "teleop"})
    assert model["counts"] == {"rendered": 2, "exact": 1, "mismatch": 1, "failed": 0}
    bad = model["scenarios"][str(top.index)]
    assert bad["verdict"] == "mismatch"
    assert bad["check"]["objective"][1] == archive.loc[top.row, "objective"]
    assert bad["check"]["objective_abs_diff"] == pytest.approx(1e-9, rel=1e-3)
    assert set(images) == {f"topdown_{i}" for i in model["order"]}  # no GIFs asked for


def test_cli_errors_name_the_key(store, tmp_path, capsys):
    run_id = store.runs[("random", "teleop", 2)]
    common = [f"tracking_uri={store.uri}", f"out={tmp_path / 'x'}", "log_to_mlflow=false"]
    assert main([f"run_id={run_id}", "top=-1"] + common) == 2
    assert "top: must be >= 0, got -1" in capsys.readouterr().err
    assert main(["run_id=0123456789abcdef"] + common) == 2
    assert "run_id: no run '0123456789abcdef'" in capsys.readouterr().err
    assert main([f"run_id={run_id}", "tops=3"] + common) == 2
    assert "tops" in capsys.readouterr().err
    assert main([f"run_id={run_id}", "eval.kind=ray"] + common) == 2
    assert "eval.kind" in capsys.readouterr().err
    assert main([f"run_id={run_id}", "downsample_dims=[5]"] + common) == 2
    assert "downsample_dims" in capsys.readouterr().err
    with pytest.raises(UsageError, match="missing required"):
        parse_args(ExploreConfig, "explore", [])


def archive_of(cells: dict[tuple[int, ...], float], dims: tuple[int, ...]) -> pd.DataFrame:
    """A synthetic final archive of any measure count: one elite per cell, measure k at the
    cell's k-th index + 0.5."""
    rows = []
    for cell, obj in cells.items():
        row = {"index": int(np.ravel_multi_index(cell, dims)), "objective": obj, "seed": 7}
        row.update({f"measures_{k}": v + 0.5 for k, v in enumerate(cell)})
        row.update({f"solution_{k}": float(k) for k in range(3)})
        rows.append(row)
    return pd.DataFrame(rows)


def nd_model(cells, dims, names):
    return page_model(archive_of(cells, dims), run={"run_id": "r1", "algo": "random",
                                                    "domain": "toy", "seed": 1, "top": 0},
                      dims=dims, ranges=[(0, d) for d in dims], measure_names=names,
                      objective={"label": "objective", "unit": "", "meaning": ""},
                      objective_range=(0.0, 10.0), selections=[], scenarios={})


def test_three_measures_show_the_best_elite_over_the_third():
    """3+ measures (docs/extending.md §1): the heatmap is the first two, each square the best
    elite over the others, ties to the lower flat index; every elite stays in the cell list
    with its full cell and replay command."""
    model = nd_model({(1, 2, 0): 4.0, (1, 2, 3): 7.0, (1, 2, 2): 7.0, (0, 0, 1): 2.0},
                     (2, 3, 4), ["a", "b", "c"])
    view = model["archive"]["view"]
    assert view["dims"] == [2, 3] and view["ranges"] == [[0.0, 2.0], [0.0, 3.0]]
    assert view["labels"] == ["a: a", "b: b"] and "(c: c)" in view["projection"]
    cells = {tuple(c["cell"]): c for c in model["cells"]}
    assert {k for k, c in cells.items() if c["shown"]} == {(1, 2, 2), (0, 0, 1)}
    assert cells[(1, 2, 3)]["xy"] == [1, 2] and not cells[(1, 2, 3)]["shown"]
    assert cells[(1, 2, 3)]["replay"].endswith("cell=1,2,3")
    assert cells[(1, 2, 3)]["measures"] == [1.5, 2.5, 3.5]


def test_one_measure_is_a_single_row():
    model = nd_model({(0,): 1.0, (4,): 3.0}, (5,), ["a"])
    view = model["archive"]["view"]
    assert view["dims"] == [5, 1] and view["ranges"][1] is None and view["projection"] is None
    assert sorted(c["xy"] for c in model["cells"]) == [[0, 0], [4, 0]]
    assert all(c["shown"] for c in model["cells"])
    two = nd_model({(0, 1): 1.0}, (2, 2), ["a", "b"])["archive"]["view"]
    assert two["dims"] == [2, 2] and two["projection"] is None


def test_cli_summary_and_exit_status(store, tmp_path, capsys):
    run_id = store.runs[("random", "teleop", 2)]
    assert main([f"run_id={run_id}", f"tracking_uri={store.uri}", f"out={tmp_path / 'c'}",
                 "log_to_mlflow=false", "top=1", "blocks=false", "gif.enabled=false"]) == 0
    out = capsys.readouterr().out
    assert "1 rendered" in out and "replays: 1 exact, 0 mismatched, 0 failed (of 1)" in out
    assert (tmp_path / "c" / "index.html").is_file()


def test_collab_explorer_names_goals_and_outcome(store, tmp_path):
    if store.collab_run is None:
        pytest.skip("the collaboration domain cannot run here")
    outcome = explore(_cfg(store, store.collab_run, tmp_path / "co", "top=1", "blocks=false",
                           "gif.enabled=false", "log_to_mlflow=false"))
    assert outcome.counts["exact"] == outcome.counts["rendered"] == 1
    scen = next(iter(outcome.model["scenarios"].values()))
    assert [p["name"] for p in scen["params"]][:2] == ["goal 1 x", "goal 1 y"]
    assert scen["outcome"][0].startswith(("both agents done", "timed out"))
    assert any("self-collision" in line for line in scen["outcome"])
    assert outcome.model["archive"]["measure_names"] == ["min_goal_distance",
                                                         "max_wrong_goal_prob"]


def test_report_heatmaps_link_to_the_explorers(store, tmp_path):
    """``heatmaps.html`` of the report: a built explorer is linked, a missing one is explained."""
    with_explorer = store.runs[("random", "teleop", 1)]      # the first-seed run of its group
    without = store.runs[("cma_mae", "teleop", 1)]
    explore(_cfg(store, with_explorer, tmp_path / "ex", "top=1", "blocks=false",
                 "gif.enabled=false"))
    report = build_report(parse_args(ReportConfig, "report", [
        f"experiment={REPORT_EXPERIMENT}", f"tracking_uri={store.uri}", f"out={tmp_path / 'r'}",
        "grid_points=20", "log_to_mlflow=false"]))
    page = report.out / "heatmaps.html"
    assert page in report.files
    text = page.read_text()
    href = re.search(rf'data-run="{with_explorer}" href="([^"]+)"', text).group(1)
    assert href.startswith("file://") and href.endswith("/explorer/index.html")
    from urllib.parse import unquote, urlparse

    assert Path(unquote(urlparse(href).path)).read_text().startswith("<!DOCTYPE html>")
    assert f'data-run="{without}"' not in text
    assert f"python -m sasgen.inspect.explore run_id={without}" in text
    assert text.count("data:image/png;base64,") == 2             # one heatmap per group


def test_dask_renders_the_same_scenarios(store, tmp_path):
    """``eval.kind=dask``: replays and pictures on workers, the same page model as in-process."""
    run_id = store.runs[("cma_mae", "teleop", 2)]
    common = ["top=2", "blocks=false", "log_to_mlflow=false", "gif.frames=3"]
    local = explore(_cfg(store, run_id, tmp_path / "local", *common))
    dask = explore(_cfg(store, run_id, tmp_path / "dask", *common, "eval.kind=dask",
                        "eval.n_workers=2"))
    assert dask.model["run"]["eval_kind"] == "dask"
    assert dask.counts == local.counts == {"rendered": 2, "exact": 2, "mismatch": 0, "failed": 0}
    assert dask.model["order"] == local.model["order"]
    for k, scen in local.model["scenarios"].items():
        other = dask.model["scenarios"][k]
        for key in ("check", "params", "outcome", "images", "used_joints", "verdict"):
            assert other[key] == scen[key], key
        wall = {"wall_s"}  # the episode's own wall time differs, every other info value agrees
        assert {i: v for i, v in other["info"].items() if i not in wall} == \
            {i: v for i, v in scen["info"].items() if i not in wall}
