"""SAS and DSAS outer loop end to end with tiny sizes (teleop and collab1), determinism."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from support import compose_config

from sasgen.run import run
from sasgen.surrogates.device import bf16_conv_supported
from sasgen.tracking import MemorySink

TINY = ["algo.inner_itrs=4", "algo.initial_sols=24", "surrogate.training.epochs=2",
        "progress=false", "tracking.enabled=false", "device=cpu"]


def _run(tmp_path, overrides, name="run"):
    mem = MemorySink()
    result = run(compose_config(TINY + overrides), output_dir=tmp_path / name, extra_sinks=[mem])
    return result, mem


@pytest.mark.parametrize("algo", ["sas", "dsas"])
@pytest.mark.parametrize("domain, budget", [("teleop", 60), ("collab1", 40)])
def test_outer_loop_end_to_end(tmp_path, algo, domain, budget):
    result, mem = _run(tmp_path, [f"algo={algo}", f"domain={domain}", f"budget={budget}", "seed=1"])
    a = result.algorithm
    assert a.evals == budget  # stops at exactly the budget
    batches = [m["evals/batch"] for _, m in mem.metrics if "evals/batch" in m]
    assert batches[0] == 24 and sum(batches) == budget
    # every successful real evaluation joined the dataset with its own grids
    assert len(a.dataset) == budget - a.failed
    grids = a.dataset.grids
    assert grids.shape[1:] == (a.domain.occupancy_channels, 32, 32)
    np.testing.assert_allclose(grids.sum(axis=(2, 3)), 1.0, atol=1e-5)
    assert len({g.tobytes() for g in grids}) > len(grids) // 2  # not one grid per batch
    # surrogate diagnostics were logged on the evaluated picks
    keys = set().union(*(m.keys() for _, m in mem.metrics[2:]))
    for key in ("surrogate/mae_objective", "surrogate/cell_hit", "surrogate/cell_manhattan",
                "surrogate/picks", "surrogate_archive/num_elites", "time/inner_s",
                "inner/zero_parent_events"):
        assert key in keys, key
    # downsampling: picks <= number of downsample cells
    picks = [m["surrogate/picks"] for _, m in mem.metrics if "surrogate/picks" in m]
    assert max(picks) <= int(np.prod(a.domain.downsample_dims))
    assert (result.output_dir / "surrogate" / "model.pt").exists()
    assert (result.output_dir / "surrogate" / "dataset.npz").exists()


@pytest.mark.parametrize("dtype", ["float32", pytest.param("bfloat16", marks=pytest.mark.skipif(
    not bf16_conv_supported("cpu"),
    reason="this CPU has no bfloat16 convolutions (oneDNN needs AMX / AVX512-BF16)"))])
def test_same_seed_same_archive_on_cpu(tmp_path, dtype):
    """Same seed, same archive, for both inference precisions (README, inference precision)."""
    args = ["algo=dsas", "domain=teleop", "budget=50", "seed=7", f"surrogate.inference.dtype={dtype}"]
    a, _ = _run(tmp_path, args, "a")
    b, _ = _run(tmp_path, args, "b")

    def frame(r):
        df = pd.DataFrame(r.algorithm.final_archive.data(return_type="pandas"))
        return df.sort_values("index").reset_index(drop=True)

    pd.testing.assert_frame_equal(frame(a), frame(b))


def test_nonfinite_predictions_are_counted_never_inserted(tmp_path, monkeypatch):
    """A surrogate that returns NaN for part of a batch: counted, kept out of the archive."""
    from sasgen.surrogates import SurrogateScorer

    original = SurrogateScorer.score

    def half_nan(self, solutions):
        out = original(self, solutions)
        obj = out.objective.copy()
        obj[::2] = np.nan
        return type(out)(obj, out.measures, out.finite & np.isfinite(obj))

    monkeypatch.setattr(SurrogateScorer, "score", half_nan)
    result, mem = _run(tmp_path, ["algo=sas", "domain=teleop", "budget=40", "seed=2"])
    counts = [m["inner/nonfinite_predictions"] for _, m in mem.metrics
              if "inner/nonfinite_predictions" in m]
    assert counts and all(c == 4 * 148 for c in counts)  # 4 itrs x every 2nd of 8 x 37
    archive = result.algorithm.surrogate_archive.data()
    assert np.all(np.isfinite(archive["objective"]))
    assert result.algorithm.evals == 40


def test_progress_bar_is_silent_without_a_terminal():
    from sasgen.tracking import Progress

    bar = Progress(total=10, enabled=True)  # pytest captures stderr: not a TTY
    assert not bar.active
    bar.update(3, qd=1.0)
    bar.close()


def test_evals_per_itr_sets_the_real_evaluations_of_every_outer_iteration(tmp_path):
    """algo.evals_per_itr=N: after the initial scenarios every outer iteration evaluates N
    (the last one what the budget leaves), more than the downsample blocks give here."""
    from sasgen.config import ConfigError

    result, mem = _run(tmp_path, ["algo=sas", "domain=teleop", "budget=64", "seed=3",
                                  "algo.evals_per_itr=15", "domain.downsample_dims=[2,2]",
                                  "algo.inner_itrs=30", "surrogate.training.epochs=20"])
    batches = [m["evals/batch"] for _, m in mem.metrics if "evals/batch" in m]
    picks = [m["surrogate/picks"] for _, m in mem.metrics if "surrogate/picks" in m]
    elites = [m["surrogate_archive/num_elites"] for _, m in mem.metrics
              if "surrogate_archive/num_elites" in m]
    assert min(elites) >= 15  # the top-up had elites enough: exactly 15 each time
    assert batches == [24, 15, 15, 10] and max(picks) <= 4
    assert result.algorithm.evals == 64
    with pytest.raises(ConfigError, match="algo.evals_per_itr"):
        _run(tmp_path, ["algo=sas", "algo.evals_per_itr=0"], "bad")


def test_inner_patience_ends_inner_loops_early(tmp_path):
    """algo.inner_patience=3: every inner loop stops once 3 iterations in a row change no
    downsample block (sasgen/qd/patience.py), well before the cap of 300; the logged count
    and the ETA's inner-loop length follow."""
    result, mem = _run(tmp_path, ["algo=dsas", "domain=teleop", "budget=80", "seed=2",
                                  "algo.inner_itrs=300", "algo.inner_patience=3",
                                  "algo.inner_tol=0.05", "surrogate.training.min_steps=60",
                                  "surrogate.training.standardize_targets=true"])
    done = [m["inner/iterations"] for _, m in mem.metrics if "inner/iterations" in m]
    assert done and all(3 <= d < 300 for d in done), str(done)
    assert result.algorithm.costs["inner_itrs"] == done[-1]


def test_initial_samples_past_the_budget_are_said(tmp_path, caplog):
    """algo.initial_sols >= budget: the run is uniform samples only, and says so."""
    with caplog.at_level("WARNING", logger="sasgen"):
        result, _ = _run(tmp_path, ["algo=sas", "domain=teleop", "budget=12"])
    assert result.algorithm.evals == 12
    assert "algo.initial_sols=24 is not below the budget of 12 evaluations" in caplog.text
