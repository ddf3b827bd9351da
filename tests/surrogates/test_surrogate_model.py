"""SurrogateModel: training, determinism, divergence, checkpoints (`search.md` §6.3)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from surrogate_helpers import synthetic

from sasgen.surrogates import SurrogateDataset, SurrogateError, SurrogateModel, merge_config

FAST_TRAIN = {"training": {"epochs": 3, "batch_size": 16}}


def make(channels=1, dim=9, cfg=FAST_TRAIN, seed=0, device="cpu"):
    return SurrogateModel(
        solution_dim=dim,
        occupancy_channels=channels,
        objective_norm=10.0,
        cfg=cfg,
        device=device,
        seed=seed,
    )


def dataset(n=48, channels=1, dim=9, seed=0):
    rng = np.random.default_rng(seed)
    ds = SurrogateDataset(solution_dim=dim, occupancy_channels=channels)
    ds.add(*synthetic(rng, n, dim, channels))
    return ds


def weights(model):
    return {k: v.clone() for k, v in model.state_dict()["pred_net"].items()} | {
        f"occ.{k}": v.clone() for k, v in model.state_dict()["occ_net"].items()
    }


def test_kl_loss_matches_hand_computation():
    """KLDivLoss(batchmean) on log-softmax outputs = Σ y (log y − log ŷ) / B."""
    model = make(channels=2)
    ds = dataset(n=4, channels=2)
    x = torch.as_tensor(ds.inputs)
    target = torch.as_tensor(ds.grids)
    model.occ_net.eval()
    with torch.no_grad():
        logp = model.occ_net(x)
    loss = torch.nn.KLDivLoss(reduction="batchmean")(logp, target)
    t = target.double().numpy()
    lp = logp.double().numpy()
    safe = np.where(t > 0, t, 1.0)
    hand = np.sum(np.where(t > 0, t * (np.log(safe) - lp), 0.0)) / 4
    assert abs(float(loss) - hand) < 1e-4 * max(1.0, abs(hand))
    # Known target: a uniform prediction against a one-hot grid costs log(1024) per channel.
    uniform = torch.full((1, 2, 32, 32), -np.log(1024.0))
    onehot = torch.zeros(1, 2, 32, 32)
    onehot[0, :, 3, 4] = 1.0
    got = torch.nn.KLDivLoss(reduction="batchmean")(uniform, onehot)
    assert abs(float(got) - 2 * np.log(1024.0)) < 1e-4


@pytest.mark.parametrize("channels", [1, 2])
def test_training_reduces_loss(channels):
    model = make(channels=channels, cfg={"training": {"epochs": 25, "batch_size": 16, "lr": 3e-3}})
    out = model.train(dataset(n=64, channels=channels))
    assert out["occ_loss"] < out["occ_loss_first"]
    assert out["pred_loss"] < 0.5 * out["pred_loss_first"]
    assert out["n_samples"] == 64 and out["batches_per_epoch"] == 4


def test_mlp_ablation_trains_and_predicts():
    cfg = merge_config({"model": "mlp", "training": {"epochs": 25, "batch_size": 16, "lr": 3e-3}})
    model = make(channels=0, dim=11, cfg=cfg)
    ds = dataset(n=64, channels=0, dim=11)
    out = model.train(ds)
    assert "occ_loss" not in out and out["pred_loss"] < out["pred_loss_first"]
    pred = model.predict(ds.inputs[:5])
    assert pred.shape == (5, 3)
    np.testing.assert_allclose(pred, model.predict_eager(ds.inputs[:5]), atol=1e-5)


def test_determinism_same_seed():
    ds = dataset(n=40)
    a, b = make(seed=3), make(seed=3)
    a.train(ds)
    b.train(ds)
    wa, wb = weights(a), weights(b)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    np.testing.assert_array_equal(a.predict(ds.inputs), b.predict(ds.inputs))
    c = make(seed=4)
    c.train(ds)
    assert not np.allclose(a.predict(ds.inputs), c.predict(ds.inputs))


def test_fast_path_matches_eager_and_is_rebuilt_after_training():
    cfg = {"training": {"epochs": 2, "batch_size": 16}, "inference": {"dtype": "float32"}}
    model = make(channels=2, cfg=cfg)
    ds = dataset(n=40, channels=2)
    x = ds.inputs[:30]
    before = model.predict(x)
    np.testing.assert_allclose(before, model.predict_eager(x), atol=1e-5)
    model.train(ds)
    after = model.predict(x)
    assert not np.allclose(before, after)
    np.testing.assert_allclose(after, model.predict_eager(x), atol=1e-5)


def test_small_dataset_one_batch_and_tiny_dataset_skipped():
    model = make(cfg={"training": {"epochs": 2, "batch_size": 64}})
    out = model.train(dataset(n=10))
    assert out["batches_per_epoch"] == 1 and not out["skipped"]
    assert model.train(dataset(n=1))["skipped"]


def test_warm_start_keeps_optimizer_state():
    model = make()
    ds = dataset(n=32)
    model.train(ds)
    steps = float(model.pred_opt.state_dict()["state"][0]["step"])
    model.train(ds)
    assert float(model.pred_opt.state_dict()["state"][0]["step"]) == 2 * steps
    assert model.rounds == 2


def test_divergence_raises_and_restores_weights():
    model = make()
    ds = dataset(n=32)
    model.train(ds)
    good = weights(model)
    pred_good = model.predict(ds.inputs)
    bad = SurrogateDataset(solution_dim=9, occupancy_channels=1)
    bad.add(ds.inputs, ds.grids, ds.targets * 1e30)  # finite targets, infinite float32 MSE
    with pytest.raises(SurrogateError, match="diverged"):
        model.train(bad)
    now = weights(model)
    assert all(torch.equal(good[k], now[k]) for k in good)
    np.testing.assert_array_equal(model.predict(ds.inputs), pred_good)
    assert model.rounds == 1


def test_save_load_round_trip(tmp_path):
    ds = dataset(n=40, channels=2)
    model = make(channels=2)
    model.train(ds)
    path = tmp_path / "model.pt"
    model.save(path)
    back = make(channels=2, seed=99).load(path)
    np.testing.assert_array_equal(model.predict(ds.inputs), back.predict(ds.inputs))
    # Optimizer and generator states came along: training continues identically.
    model.train(ds)
    back.train(ds)
    np.testing.assert_array_equal(model.predict(ds.inputs), back.predict(ds.inputs))
    state = torch.load(path, weights_only=False)
    assert {"occ_net", "occ_opt", "pred_net", "pred_opt", "generator", "config"} <= set(state)
    with pytest.raises(SurrogateError):
        make(channels=1).load(path)


def test_device_handling():
    if not torch.cuda.is_available():
        with pytest.raises(SurrogateError, match="CUDA is not available"):
            make(device="cuda")
        assert make(device="auto").device.type == "cpu"


def test_config_validation():
    with pytest.raises(ValueError, match="unknown surrogate config key"):
        merge_config({"training": {"epoch": 3}})
    with pytest.raises(ValueError):
        make(cfg={"training": {"optimizer": "sgd"}})
    adam = make(cfg={"training": {"optimizer": "adam"}})
    assert isinstance(adam.pred_opt, torch.optim.Adam)
    assert isinstance(make().pred_opt, torch.optim.AdamW)
    assert make().pred_opt.defaults["weight_decay"] == 0.01
