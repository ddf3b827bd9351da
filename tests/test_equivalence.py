"""A redesign changes no result: 10 fixed-seed runs give the archives recorded before it.

Five algorithms x teleop and collab1, seed 3, ``eval=local``: budget 100 on teleop and 60 on
collab1; SAS/DSAS with a few inner iterations, a short retrain and float32 inference. Every run
must reproduce its recorded final archive (``pandas.testing.assert_frame_equal``, rows sorted by
cell index: the same cells, elites and seeds, floats to pandas' default relative 1e-5), and a
run that differs in one setting (seed 4) must not.

Why the runs are pinned. A surrogate run's archive follows every float rounding of its
training and inference, and PyTorch picks its CPU kernels by the instruction set it finds:
ATen's vectorised loops (AVX2 / AVX-512), oneDNN's convolutions (up to AMX) and MKL's GEMM sum
in another order on another CPU, and one elite that lands elsewhere moves the rest of the search
(on an AVX-512 CPU dsas-collab1 gave 52 elites instead of 54). No tolerance fits a search that
diverges, so the kernels are pinned to a level every x86-64 CPU has: all runs execute in child
processes (``--emit``, 2 at a time, started once per session) whose environment sets
``ATEN_CPU_CAPABILITY=default`` (ATen's baseline kernels, no AVX), ``ONEDNN_MAX_CPU_ISA=SSE41``
(also by oneDNN's older ``DNNL_`` name, float32 math strict) and ``MKL_CBWR=COMPATIBLE`` (MKL's
conditional numerical reproducibility: one code path on every CPU), and one thread per pool,
whatever the parent's environment says (:data:`PINS`). The libraries read these variables when
torch loads, hence the child processes; each child prints the levels its kernels report and the
test checks them. ``surrogate.inference.dtype=float32`` keeps bfloat16 out. NumPy's OpenBLAS
(the domains' and pyribs' linear algebra) keeps the kernels the machine gives it.

Recordings. First made from the code before the plugin redesign, unpinned, on a CPU other than
this 2-core AVX2 EPYC's: there the four surrogate runs gave other archives, from the code before
the redesign just as from the code after it (the same archives, pinned and unpinned). All 10
were remade under the pins (``python tests/test_equivalence.py --record`` runs the same pinned
child processes) from the code after the redesign, whose pinned archives equal those of the code
before it; the model-free ones are the first recordings' to the tolerance above.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

DATA = Path(__file__).resolve().parent / "data" / "equivalence"

_SURROGATE = ["algo.inner_itrs=20", "algo.initial_sols=40", "surrogate.training.epochs=3",
              "surrogate.training.min_steps=20", "surrogate.training.standardize_targets=true",
              "algo.zero_parent=skip", "device=cpu", "surrogate.inference.dtype=float32"]
ALGOS = {
    "random": [],
    "map_elites": [],
    "cma_mae": [],
    "sas": [o for o in _SURROGATE if not o.startswith("algo.zero_parent")],  # a DSAS key
    "dsas": _SURROGATE,
}
BUDGETS = {"teleop": 100, "collab1": 60}

# The kernel pins of the child processes (module docstring); they override the parent's values.
PINS = {
    "ATEN_CPU_CAPABILITY": "default",
    "ONEDNN_MAX_CPU_ISA": "SSE41",
    "DNNL_MAX_CPU_ISA": "SSE41",
    "ONEDNN_DEFAULT_FPMATH_MODE": "STRICT",
    "DNNL_DEFAULT_FPMATH_MODE": "STRICT",
    "MKL_CBWR": "COMPATIBLE",
    # one thread everywhere, also in the evaluation processes (the runs say threads=1)
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}
# What each child's kernels report under the pins (checked before its runs).
_KERNEL_REPORT = ("aten:DEFAULT", "isa:Intel SSE4.1", "CNR:COMPATIBLE")


def _overrides(algo: str, domain: str, seed: int = 3) -> list[str]:
    return [f"algo={algo}", f"domain={domain}", f"seed={seed}", f"budget={BUDGETS[domain]}",
            "eval=local", "tracking.enabled=false", "progress=false", "checkpoint=false",
            "threads=1", *ALGOS[algo]]


CASES = {f"{a}-{d}": _overrides(a, d) for d in BUDGETS for a in ALGOS}
# The fix for two goals in one human-MDP cell (docs/deviations.md §14) turned one failed
# scenario of map_elites-collab1 into an outcome, so that recording was remade; under the
# reference's rule the run still gives the archive recorded before the fix.
CASES["map_elites-collab1-reference"] = [*_overrides("map_elites", "collab1"),
                                          "domain.shared_goal_cell=error"]
# A run that differs from a recorded one in its seed only: its archive must differ.
CHANGED = ("map_elites-teleop", "map_elites-teleop-seed4")
RUNS = {**CASES, CHANGED[1]: _overrides("map_elites", "teleop", seed=4)}


def final_archive(run_id: str, out: Path) -> pd.DataFrame:
    """The run's final archive, rows sorted by cell index (in this process: unpinned)."""
    from support import compose_config

    from sasgen.run import run

    result = run(compose_config(RUNS[run_id]), output_dir=out)
    df = pd.DataFrame(result.algorithm.final_archive.data(return_type="pandas"))
    return df.sort_values("index").reset_index(drop=True)


def _report_kernels() -> None:
    """Prints the kernel levels in force (ATen's; oneDNN's and MKL's own verbose lines)."""
    import torch

    print(f"aten:{torch.backends.cpu.get_cpu_capability()}", flush=True)
    x = torch.ones(1, 1, 3, 3)
    with torch.backends.mkldnn.verbose(torch.backends.mkldnn.VERBOSE_ON):
        torch.ops.mkldnn._convolution_pointwise(x, x, torch.zeros(1), [1, 1], [1, 1], [1, 1],
                                                1, "none", [], "")
    with torch.backends.mkl.verbose(torch.backends.mkl.VERBOSE_ON):
        torch.ones(8, 8) @ torch.ones(8, 8)


def _emit(out_dir: Path, run_ids: list[str]) -> None:
    """Child process: the kernel report, then ``<out_dir>/<run_id>.parquet`` for every run."""
    import tempfile

    _report_kernels()
    for run_id in run_ids:
        with tempfile.TemporaryDirectory() as tmp:
            final_archive(run_id, Path(tmp) / "run").to_parquet(out_dir / f"{run_id}.parquet")


def pinned_archives(run_ids: list[str], out_dir: Path) -> dict[str, pd.DataFrame]:
    """The final archives of ``run_ids`` from child processes with pinned kernels (2 children
    where 2 cores are free to us: each run is single-threaded and seeded, so no result depends
    on which child runs it)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, **PINS}
    n = max(1, min(2, len(os.sched_getaffinity(0)), len(run_ids)))
    cost = {r: BUDGETS[r.split("-")[1]] * (3 if "sas" in r else 1) for r in run_ids}
    shares: list[list[str]] = [[] for _ in range(n)]
    for r in sorted(run_ids, key=cost.get, reverse=True):  # greedy: the largest first
        min(shares, key=lambda s: sum(map(cost.get, s))).append(r)
    children = [subprocess.Popen([sys.executable, __file__, "--emit", str(out_dir), *share],
                                 env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                 text=True) for share in shares]
    for child in children:
        log, _ = child.communicate(timeout=3600)
        assert child.returncode == 0, log[-4000:]
        missing = [k for k in _KERNEL_REPORT if k not in log]
        assert not missing, f"the child's kernels are not pinned ({missing} missing):\n{log[:3000]}"
    return {r: pd.read_parquet(out_dir / f"{r}.parquet") for r in run_ids}


def _runs_of(item: pytest.Item) -> list[str]:
    params = getattr(getattr(item, "callspec", None), "params", {})
    if "case" in params:
        return [params["case"]]
    return [CHANGED[1]] if item.name == "test_a_changed_run_changes_the_archive" else []


@pytest.fixture(scope="session")
def pinned(request, tmp_path_factory) -> dict[str, pd.DataFrame]:
    """The pinned archives of the runs this session's selected tests compare, in one batch."""
    wanted = sorted({r for item in request.session.items for r in _runs_of(item)})
    return pinned_archives(wanted, tmp_path_factory.mktemp("pinned"))


@pytest.mark.parametrize("case", list(CASES))
def test_archive_matches_the_recording(pinned, case):
    expected = pd.read_parquet(DATA / f"{case.replace('-', '_')}.parquet")
    got = pinned[case]
    assert len(got) > 0
    pd.testing.assert_frame_equal(got, expected)


def test_a_changed_run_changes_the_archive(pinned):
    """The comparison can fail: the recorded run with seed 4 instead of 3 gives another
    archive."""
    expected = pd.read_parquet(DATA / f"{CHANGED[0].replace('-', '_')}.parquet")
    got = pinned[CHANGED[1]]
    assert len(got) > 0
    with pytest.raises(AssertionError):
        pd.testing.assert_frame_equal(got, expected)


if __name__ == "__main__":
    # python tests/test_equivalence.py --record: remakes the recordings under the pins.
    if sys.argv[1:2] == ["--emit"]:  # the pinned child (started by pinned_archives)
        _emit(Path(sys.argv[2]), sys.argv[3:])
        raise SystemExit(0)
    if sys.argv[1:] != ["--record"]:
        raise SystemExit("usage: python tests/test_equivalence.py --record")
    import shutil
    import tempfile

    DATA.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for case, df in pinned_archives(list(CASES), Path(tmp)).items():
            shutil.copyfile(Path(tmp) / f"{case}.parquet",
                            DATA / f"{case.replace('-', '_')}.parquet")
            print(f"{case:>18}: {len(df)} elites, QD-score {df['objective'].sum():.3f}")
