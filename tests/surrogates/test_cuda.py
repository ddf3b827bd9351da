"""The CUDA path (skipped without a GPU): training, inference, Jacobians, files across devices.

Run on a GPU machine with ``benchmarks/cuda_check.sh``.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from surrogate_helpers import TeleopLikeDomain, synthetic

from sasgen.surrogates import SurrogateDataset, SurrogateModel, SurrogateScorer

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")


def _model(device: str) -> SurrogateModel:
    return SurrogateModel(solution_dim=9, occupancy_channels=1, objective_norm=10.0,
                          cfg={"training": {"epochs": 2, "batch_size": 16}}, device=device, seed=0)


def test_cuda_trains_predicts_and_moves_to_cpu(tmp_path):
    rng = np.random.default_rng(0)
    ds = SurrogateDataset(solution_dim=9, occupancy_channels=1)
    ds.add(*synthetic(rng, 64, 9, 1))
    gpu = _model("cuda")
    out = gpu.train(ds)
    assert np.isfinite(out["pred_loss"])
    pred = gpu.predict(ds.inputs)
    scorer = SurrogateScorer(gpu, TeleopLikeDomain())
    obj, meas, jac, finite = scorer.score_with_jacobian(ds.inputs[:8].astype(np.float64))
    assert finite.all() and jac.shape == (8, 3, 9)
    gpu.save(tmp_path / "model.pt")
    cpu = _model("cpu").load(tmp_path / "model.pt")
    np.testing.assert_allclose(cpu.predict(ds.inputs), pred, atol=1e-4)
    cpu.save(tmp_path / "cpu.pt")
    back = _model("cuda").load(tmp_path / "cpu.pt")
    np.testing.assert_allclose(back.predict(ds.inputs), pred, atol=1e-4)


def test_checkpoint_pickle_moves_between_cuda_and_cpu():
    """A model pickled on the GPU (as in checkpoint.pkl) unpickles device-free, resumes on the
    CPU with the same predictions and continued training, and moves back to the GPU."""
    import pickle

    rng = np.random.default_rng(0)
    ds = SurrogateDataset(solution_dim=9, occupancy_channels=1)
    ds.add(*synthetic(rng, 64, 9, 1))
    gpu = _model("cuda")
    gpu.train(ds)
    restored = pickle.loads(pickle.dumps(gpu))
    assert restored.device.type == "cuda"
    cpu = restored.to("cpu")
    np.testing.assert_allclose(cpu.predict(ds.inputs), gpu.predict(ds.inputs), atol=1e-4)
    assert np.isfinite(cpu.train(ds)["pred_loss"])
    back = pickle.loads(pickle.dumps(cpu)).to("cuda")
    np.testing.assert_allclose(back.predict(ds.inputs), cpu.predict(ds.inputs), atol=1e-4)
    assert all(p.is_cuda for p in back.pred_net.parameters())
    for slot in back.pred_opt.state.values():
        assert all(v.is_cuda for k, v in slot.items() if torch.is_tensor(v) and k != "step")
