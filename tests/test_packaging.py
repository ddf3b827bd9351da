"""A regular (non-editable) install works: the wheel carries the configs, the license and
the entry point, and composes a run's config from any directory (issue 13)."""

from __future__ import annotations

import email
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "sasgen", src / "sasgen",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation",
         "-q", "-w", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (path,) = out.glob("sasgen-*.whl")
    return path


def test_wheel_carries_configs_license_and_metadata(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for cfg in ("config.yaml", "report.yaml", "algo/dsas.yaml", "domain/collab1.yaml",
                "surrogate/occupancy.yaml", "eval/local.yaml", "experiment/cpu_preset.yaml"):
        assert f"sasgen/conf/{cfg}" in names, cfg
    assert "sasgen/domains/robot/mico.urdf" in names
    meta_name = next(n for n in names if n.endswith(".dist-info/METADATA"))
    meta = email.message_from_bytes(zipfile.ZipFile(wheel).read(meta_name))
    assert meta["License-Expression"] == "MIT"
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    requires = " ".join(meta.get_all("Requires-Dist"))
    for dep in ("torch==2.13.0", "pyyaml", "threadpoolctl", "bokeh"):
        assert dep in requires.lower(), dep


def test_installed_wheel_composes_from_another_directory(wheel, tmp_path):
    site = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q",
                           "--target", str(site), str(wheel)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}
    where = subprocess.run([sys.executable, "-c", "import sasgen; print(sasgen.__file__)"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, timeout=120)
    assert Path(where.stdout.strip()).is_relative_to(site), where.stdout + where.stderr
    job = subprocess.run([sys.executable, "-m", "sasgen", "algo=dsas", "domain=collab1",
                          "--cfg", "job"], cwd=elsewhere, env=env, capture_output=True,
                         text=True, timeout=300)
    assert job.returncode == 0, job.stderr[-3000:]
    import yaml

    cfg = yaml.safe_load(job.stdout)
    assert cfg["algo"]["_target_"] == "sasgen.algorithms.surrogate_assisted.DSAS"
    assert cfg["algo"]["name"] == "dsas"
    assert cfg["domain"]["name"] == "collab1"
    assert cfg["surrogate"]["model"] == "occupancy"
    assert not (elsewhere / "outputs").exists()
