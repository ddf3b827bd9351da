"""A single-node SLURM cluster for the tests here: ``.ci/slurm_up.sh`` starts one (CI runs it
before the tests); the ``slurm`` fixture skips, with the reason, where none answers."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SLURM_UP = Path(__file__).resolve().parents[2] / ".ci" / "slurm_up.sh"


def slurm_problem() -> str | None:
    """Why SLURM cannot take jobs here, or None when ``sinfo`` shows a usable node."""
    missing = [c for c in ("sinfo", "sbatch", "scancel") if shutil.which(c) is None]
    if missing:
        return f"no SLURM client ({', '.join(missing)} not on PATH)"
    try:
        proc = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True,
                              timeout=15)
    except subprocess.TimeoutExpired:
        return "sinfo did not answer within 15 s"
    states = proc.stdout.split()
    if proc.returncode != 0 or not states:
        return f"sinfo failed: {' '.join((proc.stderr or proc.stdout).split())[:300]}"
    if not any(s.rstrip("*~#") in ("idle", "mixed", "allocated", "completing") for s in states):
        return f"no SLURM node takes jobs (sinfo: {' '.join(states)})"
    return None


@pytest.fixture(scope="session")
def slurm() -> None:
    """A SLURM cluster that takes jobs: the running one, else (as root) one started once by
    ``.ci/slurm_up.sh``; otherwise the test skips with the reason."""
    problem = slurm_problem()
    if problem and os.geteuid() == 0 and SLURM_UP.is_file():
        try:
            up = subprocess.run(["bash", str(SLURM_UP)], capture_output=True, text=True,
                                timeout=600)
            why = " ".join(up.stderr.split())[-300:] if up.returncode else ""
        except (OSError, subprocess.TimeoutExpired) as exc:
            why = f"{SLURM_UP.name} did not run ({exc})"
        problem = slurm_problem()
        if problem and why:
            problem = f"{problem}; {SLURM_UP.name}: {why}"
    if problem:
        pytest.skip(f"SLURM unavailable: {problem}")
