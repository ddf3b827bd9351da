"""Figures without pyplot (:mod:`sasgen.viz.figures`): no library module switches matplotlib's
backend, and every figure of the report and replay is drawn under the caller's backend."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

from PIL import Image

from sasgen.viz.figures import FIGURE_DPI

ROOT = Path(__file__).resolve().parents[2]


def test_no_library_module_switches_the_matplotlib_backend():
    offenders = []
    for path in sorted((ROOT / "sasgen").rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr in ("use", "switch_backend") \
                    and isinstance(node.func.value, ast.Name) \
                    and node.func.value.id in ("matplotlib", "mpl", "plt", "pyplot"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
            if isinstance(node, ast.ImportFrom) and node.module == "matplotlib" \
                    and any(a.name == "use" for a in node.names):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def test_plotting_keeps_the_callers_backend(tmp_path):
    """Every figure of the report and replay drawn under MPLBACKEND=svg: the backend stays."""
    script = f"""
import json, numpy as np, pandas as pd
from pathlib import Path
from sasgen.report.curves import GroupCurve, plot_curves
from sasgen.report.heatmaps import ArchivePanel, plot_heatmap_grid
from sasgen.domains.tabletop.topdown import plot_topdown
out = Path({str(tmp_path)!r})
g = np.linspace(0, 10, 5)
plot_curves([GroupCurve(domain="teleop", label="random", grid=g, runs=g[None], mean=g,
                        se=g * 0, n=np.ones(5, int))], out / "c.png")
plot_heatmap_grid([ArchivePanel(domain="teleop", label="random",
                                archive=pd.DataFrame({{"index": [3], "objective": [2.0]}}),
                                dims=(4, 3), ranges=((0, 1), (0, 1)), objective_range=(0, 10),
                                measure_names=("a", "b"))], out / "h.png")
t = np.arange(1, 5) * 0.025
plot_topdown({{"t": t, "robot_ee": np.column_stack([t, t, t]),
               "goals": np.array([[0.6, 0.0, 0.96], [0.6, 0.1, 0.96]])}}, out / "t.png",
             regions=())
import matplotlib
print(json.dumps(matplotlib.get_backend()))
"""
    env = {**__import__("os").environ, "MPLBACKEND": "svg", "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=env, timeout=120, check=False)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1]) == "svg"
    for name in ("c.png", "h.png", "t.png"):
        with Image.open(tmp_path / name) as im:
            assert min(im.info["dpi"]) >= FIGURE_DPI - 0.5, name
