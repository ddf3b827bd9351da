"""The explorer page in headless Chromium: offline load, click a cell, the scenario appears.

Drives Debian's ``chromium`` through Playwright's Python API (``executable_path``: Playwright's
own browser downloads are never used). Chromium is a system package of the install, not of the
tests: ``.ci/run`` installs it (``apt-get install -y chromium``) before the README's test
command. Where it is missing, or Playwright is not installed (``pip install -e ".[dev]"``), the
tests are skipped with the reason at collection, before anything slow (the run store, sasgen's
imports). Screenshots go to pytest's temporary folder and, when ``SASGEN_TEST_ARTIFACTS`` names
a folder, there as well.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
from pathlib import Path

import pytest

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]


def _find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else None


CHROMIUM = _find_chromium()
# Checked at collection: a missing browser skips at once, before the run store is built.
pytestmark = [
    pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed "
                       "(apt-get install -y chromium; .ci/run does it)"),
    pytest.mark.skipif(importlib.util.find_spec("playwright") is None,
                       reason="Playwright is not installed (pip install -e '.[dev]')"),
]


@pytest.fixture(scope="session")
def browser():
    """The system Chromium (installed by ``.ci/run``; README, "Tests") under Playwright."""
    from playwright import sync_api

    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def _offline_page(browser, blocked: list[str]):
    """A page that may load only file: and data: URLs (everything else is aborted, recorded)."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)

    def route(r):
        if r.request.url.startswith(("file:", "data:")):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    return page, errors


def _save_shot(page, tmp_path: Path, name: str) -> Path:
    shot = tmp_path / name
    page.screenshot(path=str(shot), full_page=True)
    target = os.environ.get("SASGEN_TEST_ARTIFACTS")
    if target:
        Path(target).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(target) / name)
    return shot


def _num(text: str) -> float:
    return float(text.split()[0])


def test_click_a_cell_shows_its_scenario_offline(browser, store, tmp_path):
    from sasgen.inspect.explore import main  # imported here: a skip costs no sasgen import

    run_id = store.runs[("random", "teleop", 1)]
    out = tmp_path / "explorer"
    # The tiny run of the store fixture, then the explorer through its command line.
    assert main([f"run_id={run_id}", f"tracking_uri={store.uri}", f"out={out}", "top=2",
                 "downsample_dims=[1,2]", "log_to_mlflow=false", "gif.frames=4",
                 "gif.width=96", "gif.height=72", "gif.trail=4"]) == 0
    model = json.loads((out / "explorer.json").read_text())
    cells = {c["index"]: c for c in model["cells"]}
    assert len(model["order"]) >= 2
    blocked: list[str] = []
    page, errors = _offline_page(browser, blocked)
    page.goto((out / "index.html").as_uri())
    page.wait_for_selector("body[data-ready=true]", timeout=15_000)
    # The top elite is shown first; click the second rendered one.
    assert page.get_attribute("#detail", "data-index") == str(model["order"][0])
    target = cells[model["order"][1]]
    cell = ",".join(map(str, target["cell"]))
    page.hover(f'#heatmap rect[data-cell="{cell}"]')
    tip = page.inner_text("#tooltip")
    assert f"cell ({', '.join(map(str, target['cell']))})" in tip and "rendered" in tip
    page.click(f'#heatmap rect[data-cell="{cell}"]')
    assert page.get_attribute("#detail", "data-cell") == cell
    assert page.inner_text("#detail-title") == f"Cell ({', '.join(map(str, target['cell']))})"
    # Its numbers ...
    obj = _num(page.inner_text('#detail-numbers tr[data-key="objective"] td'))
    assert obj == pytest.approx(target["objective"], rel=1e-7)
    for name, value in zip(model["archive"]["measure_names"], target["measures"]):
        assert _num(page.inner_text(f'#detail-numbers tr[data-key="{name}"] td')) == \
            pytest.approx(value, rel=1e-7)
    assert page.inner_text("#detail-verdict") == "replay exact"
    scen = model["scenarios"][str(target["index"])]
    assert page.inner_text("#detail-outcome li") == scen["outcome"][0]
    assert page.locator("#detail-params tr").count() == 1 + 9   # header + the 9 teleop θ
    # ... and its pictures, decoded from the embedded data URIs.
    for sel in ("#detail-topdown", "#detail-gif"):
        assert page.get_attribute(sel, "src").startswith("data:image/")
        assert page.eval_on_selector(sel, "img => img.complete && img.naturalWidth") > 0
    assert page.eval_on_selector("#detail-gif", "img => img.naturalWidth") == 96
    assert page.get_attribute("#replay-cmd", "value") == target["replay"]
    assert "0 mismatched, 0 failed" in page.inner_text("#verification")
    _save_shot(page, tmp_path, "explorer_rendered_cell.png")

    # A cell that was not pre-rendered shows its numbers and the replay command only.
    other = next((c for c in model["cells"] if not c["rendered"]), None)
    if other is not None:
        page.click(f'#heatmap rect[data-cell="{",".join(map(str, other["cell"]))}"]')
        assert page.is_visible("#not-rendered")
        assert page.locator("#detail-topdown").count() == 0
        assert page.get_attribute("#replay-cmd", "value") == other["replay"]
        assert _num(page.inner_text('#detail-numbers tr[data-key="objective"] td')) == \
            pytest.approx(other["objective"], rel=1e-7)
    assert blocked == [] and errors == []
    page.close()


def test_mismatch_banner(browser, store, tmp_path):
    """A page whose model counts a mismatch says so in its banner and on the scenario."""
    from sasgen.inspect.explore import ExploreConfig, explore, write_page
    from sasgen.report.config import parse_args

    run_id = store.runs[("random", "teleop", 2)]
    outcome = explore(parse_args(ExploreConfig, "explore", [
        f"run_id={run_id}", f"tracking_uri={store.uri}", f"out={tmp_path / 'e'}", "top=1",
        "blocks=false", "gif.enabled=false", "log_to_mlflow=false"]))
    model = outcome.model
    index = str(model["order"][0])
    model["scenarios"][index]["verdict"] = "mismatch"
    model["counts"].update(exact=0, mismatch=1)
    html = outcome.page.read_text()
    images = json.loads(html.split('id="explorer-images" type="application/json">', 1)[1]
                        .split("</script>", 1)[0])
    page_path = write_page(model, images, tmp_path / "mismatch.html")
    blocked: list[str] = []
    page, errors = _offline_page(browser, blocked)
    page.goto(page_path.as_uri())
    page.wait_for_selector("body[data-ready=true]", timeout=15_000)
    assert page.get_attribute("#verification", "class") == "bad"
    assert "1 mismatched" in page.inner_text("#verification")
    assert page.inner_text("#detail-verdict") == "replay MISMATCH"
    assert page.is_visible("#detail-mismatch")
    assert blocked == [] and errors == []
    page.close()


def test_a_three_measure_archive_draws_its_projection(browser, tmp_path):
    """A final archive of three measures: one square per (first, second) cell pair, the best
    elite over the third, and a click shows that elite's full cell."""
    from test_explore import nd_model

    from sasgen.inspect.explore import write_page

    model = nd_model({(1, 2, 0): 4.0, (1, 2, 3): 7.0, (1, 2, 2): 7.0, (0, 0, 1): 2.0},
                     (2, 3, 4), ["a", "b", "c"])
    path = write_page(model, {}, tmp_path / "three.html")
    blocked: list[str] = []
    page, errors = _offline_page(browser, blocked)
    page.goto(path.as_uri())
    page.wait_for_selector("body[data-ready=true]", timeout=15_000)
    assert page.locator("#heatmap rect.cell").count() == 2
    assert page.locator('#heatmap rect[data-cell="1,2,3"]').count() == 0
    assert "3 measures" in page.inner_text("#projection")
    page.hover('#heatmap rect[data-cell="1,2,2"]')
    assert "cell (1, 2, 2)" in page.inner_text("#tooltip")
    page.click('#heatmap rect[data-cell="1,2,2"]')
    assert page.inner_text("#detail-title") == "Cell (1, 2, 2)"
    assert page.get_attribute("#replay-cmd", "value").endswith("cell=1,2,2")
    _save_shot(page, tmp_path, "explorer_three_measures.png")
    assert blocked == [] and errors == []
    page.close()
