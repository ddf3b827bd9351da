"""Retraining one outer iteration ahead (algo.pipeline; sasgen/algorithms/pipeline.py)."""

from __future__ import annotations

import pandas as pd
import pytest
from support import compose_config

from sasgen.run import run
from sasgen.surrogates import SurrogateError, SurrogateModel
from sasgen.tracking import MemorySink

BASE = ["algo=dsas", "domain=teleop", "budget=120", "seed=2", "algo.inner_itrs=10",
        "algo.initial_sols=30", "surrogate.training.steps=30", "surrogate.training.new_share=0.5",
        "surrogate.training.standardize_targets=true", "threads=1", "progress=false",
        "tracking.enabled=false", "device=cpu", "checkpoint=false"]


def _run(tmp_path, mode, name=None):
    mem = MemorySink()
    result = run(compose_config(BASE + [f"algo.pipeline={mode}"]),
                 output_dir=tmp_path / (name or mode), extra_sinks=[mem])
    frame = pd.DataFrame(result.algorithm.final_archive.data(return_type="pandas"))
    return result.algorithm, frame.sort_values("index").reset_index(drop=True), mem


def test_the_second_process_trains_exactly_as_this_one(tmp_path):
    """pipeline=process gives the archive of pipeline=inline (the same stale schedule in this
    process), which differs from the paper's schedule (pipeline=off): the staleness is real,
    and where the retrain runs does not change it."""
    inline, a, mem = _run(tmp_path, "inline")
    process, b, _ = _run(tmp_path, "process")
    _, off, _ = _run(tmp_path, "off")
    assert inline.itr >= 4 and inline.evals == 120
    pd.testing.assert_frame_equal(a, b)
    assert not a.equals(off)
    assert inline.model.rounds == process.model.rounds == inline.itr - 1
    waits = [m for _, m in mem.metrics if "time/train_wait_s" in m]
    assert len(waits) == inline.itr - 2  # every outer iteration after the first retrain
    assert process._trainer is None  # closed at the end of the run


def test_a_failed_background_retrain_is_counted_and_the_run_goes_on(tmp_path, monkeypatch):
    train = SurrogateModel.train

    def flaky(self, dataset, on_step=None):
        if self.rounds == 2:
            raise SurrogateError("surrogate downstream training diverged (test)")
        return train(self, dataset, on_step)

    monkeypatch.setattr(SurrogateModel, "train", flaky)
    algo, frame, mem = _run(tmp_path, "inline")
    assert algo.evals == 120 and algo.totals["train_failures"] >= 1
    assert any(m.get("surrogate/train_failed") == 1.0 for _, m in mem.metrics)


def test_bad_pipeline_value_is_refused_with_its_key():
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException, match="algo.pipeline") as info:
        compose_config(BASE + ["algo.pipeline=threads"])
    assert "off, process, inline" in str(info.value.__cause__)
