"""Retraining one outer iteration ahead (algo.pipeline; sasgen/algorithms/pipeline.py)."""

from __future__ import annotations

import os
import signal

import numpy as np
import pandas as pd
import pytest
from support import compose_config

from sasgen.algorithms.pipeline import BackgroundTrainer
from sasgen.run import run
from sasgen.surrogates import SurrogateDataset, SurrogateError, SurrogateModel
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
    """The algorithm's own settings schema types algo.* when the config is checked (before
    any work), naming the key and the choices."""
    from sasgen.assembly import validate
    from sasgen.config import ConfigError

    with pytest.raises(ConfigError, match=r"algo\.pipeline: .*off, process, inline"):
        validate(compose_config(BASE + ["algo.pipeline=threads"]))


def test_a_dead_trainer_process_is_a_counted_training_failure(tmp_path):
    """The retrain's process killed mid-retrain (out of memory, a signal): that retrain comes
    back as an error (the algorithm counts it and keeps its model, as for a diverged one) and
    the next retrain gets a new process."""
    model = SurrogateModel(solution_dim=9, occupancy_channels=1, objective_norm=10.0,
                           cfg={"training": {"steps": 5, "batch_size": 8}}, device="cpu")
    data = SurrogateDataset(solution_dim=9, occupancy_channels=1)
    rng = np.random.default_rng(0)
    grids = rng.random((16, 1, 32, 32))
    data.add(rng.random((16, 9)), grids / grids.sum(axis=(2, 3), keepdims=True), rng.random((16, 3)))
    trainer = BackgroundTrainer()
    try:
        trainer.submit(model, data)
        trained, losses, error = trainer.result()
        assert error is None and trained.rounds == 1 and losses["steps"] == 10
        model.cfg["training"]["steps"] = 100_000  # a retrain still running at the kill
        trainer.submit(model, data)
        pid = next(iter(trainer._pool._processes))
        os.kill(pid, signal.SIGKILL)
        _, _, error = trainer.result()
        assert error is not None and "died" in error
        model.cfg["training"]["steps"] = 5
        trainer.submit(model, data)  # a new process
        trained, _, error = trainer.result()
        assert error is None and trained.rounds == 1
    finally:
        trainer.close()
