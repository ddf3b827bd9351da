"""SurrogateModel: training, determinism, divergence, checkpoints (`docs/surrogate.md` §3)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch
from surrogate_helpers import synthetic

from sasgen.config import ConfigError
from sasgen.surrogates import SurrogateDataset, SurrogateError, SurrogateModel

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
    cfg = {"model": "mlp", "training": {"epochs": 25, "batch_size": 16, "lr": 3e-3}}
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
    state = torch.load(path, weights_only=True)
    assert {"occ_net", "occ_opt", "pred_net", "pred_opt", "generator", "config"} <= set(state)
    with pytest.raises(SurrogateError):
        make(channels=1).load(path)


def test_pickle_is_device_free_and_resumes_identically():
    """In a checkpoint the model pickles as constructor arguments plus CPU tensors (so a file
    written on a GPU opens on a CPU-only machine); unpickled, it predicts and trains on
    exactly like the original, including optimizer and shuffling-generator states."""
    import pickle

    ds = dataset(n=40, channels=2)
    model = make(channels=2, cfg={"training": {"epochs": 3, "batch_size": 16,
                                               "standardize_targets": True}})
    model.train(ds)
    state = model.__getstate__()
    tensors = []

    def walk(v):
        if torch.is_tensor(v):
            tensors.append(v)
        elif isinstance(v, dict):
            [walk(x) for x in v.values()]
        elif isinstance(v, (list, tuple)):
            [walk(x) for x in v]

    walk(state)
    assert tensors and all(t.device.type == "cpu" for t in tensors)
    assert not any(isinstance(v, torch.nn.Module) for v in state.values())
    back = pickle.loads(pickle.dumps(model))
    assert back.to("cpu") is back and back.device.type == "cpu"
    np.testing.assert_array_equal(model.predict(ds.inputs), back.predict(ds.inputs))
    a, b = model.train(ds), back.train(ds)
    a.pop("time_s"), b.pop("time_s")
    assert a == b  # the same loss curve
    np.testing.assert_array_equal(model.predict(ds.inputs), back.predict(ds.inputs))


def test_device_handling():
    if not torch.cuda.is_available():
        with pytest.raises(SurrogateError, match="CUDA is not available"):
            make(device="cuda")
        assert make(device="auto").device.type == "cpu"


def test_config_validation():
    with pytest.raises(ConfigError, match="surrogate.training.epoch"):
        make(cfg={"training": {"epoch": 3}})
    with pytest.raises(ConfigError, match="surrogate.training.optimizer"):
        make(cfg={"training": {"optimizer": "sgd"}})
    with pytest.raises(ConfigError, match="surrogate.training.batch_size"):
        make(cfg={"training": {"batch_size": 1}})
    with pytest.raises(ConfigError, match="surrogate.model"):
        make(cfg={"model": "gp"})
    adam = make(cfg={"training": {"optimizer": "adam"}})
    assert isinstance(adam.pred_opt, torch.optim.Adam)
    assert isinstance(make().pred_opt, torch.optim.AdamW)
    assert make().pred_opt.defaults["weight_decay"] == 0.01


def test_standardized_targets_round_trip(tmp_path):
    """standardize_targets: the nets learn z-scores of the dataset's targets; predict() maps
    them back; the shift and scale travel with the weights."""
    ds = dataset(n=48, channels=1)
    cfg = {"training": {"epochs": 3, "batch_size": 16, "standardize_targets": True}}
    model = make(cfg=cfg)
    model.train(ds)
    np.testing.assert_allclose(model.target_shift.numpy(), ds.targets.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(model.target_scale.numpy(), ds.targets.std(axis=0), rtol=1e-4)
    with torch.inference_mode():
        z = model.fast_net(torch.as_tensor(ds.inputs[:5]))
    expected = z.double().numpy() * ds.targets.std(axis=0) + ds.targets.mean(axis=0)
    np.testing.assert_allclose(model.predict(ds.inputs[:5]), expected, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(model.predict_eager(ds.inputs[:5]), model.predict(ds.inputs[:5]),
                               atol=1e-4)
    path = tmp_path / "model.pt"
    model.save(path)
    back = make(cfg=cfg, seed=5).load(path)
    np.testing.assert_array_equal(back.predict(ds.inputs), model.predict(ds.inputs))
    plain = make()
    plain.train(ds)
    assert plain.target_scale is None  # off by default (the paper's training)


def test_min_steps_raises_the_epochs_of_small_datasets():
    """min_steps: 40 samples at batch 16 are 2 steps an epoch; 3 epochs give 6 steps, so
    min_steps=10 trains 5 epochs; a dataset with enough steps keeps its configured epochs."""
    cfg = {"training": {"epochs": 3, "batch_size": 16, "min_steps": 10}}
    out = make(cfg=cfg).train(dataset(n=40))
    assert out["occ_epochs"] == 5 and out["pred_epochs"] == 5
    out = make(cfg=cfg).train(dataset(n=80))  # 5 steps an epoch x 3 = 15 >= 10
    assert out["occ_epochs"] == 3 and out["pred_epochs"] == 3
    out = make().train(dataset(n=40))
    assert out["occ_epochs"] == 3


@pytest.mark.parametrize("channels", [1, 2])
def test_fast_layers_follow_the_module_path(channels):
    """training.fast_layers re-arranges slow layers (fast_train.py) without changing the
    function. In float64 (where rounding cannot hide a real difference) 12 AdamW steps of both
    forms give the same loss trajectory and weights to 1e-9. In float32 the trajectories agree
    to ~1e-3 only: the conv / linear biases in front of a BatchNorm have a true gradient of 0,
    so their float32 gradients are rounding noise, and Adam's first steps turn the sign of any
    near-zero gradient into a full learning-rate step, whatever path computed it."""
    from sasgen.surrogates.fast_train import occupancy_forward, predict_forward

    ds = dataset(n=64, channels=channels)
    model = make(channels=channels)
    x = torch.as_tensor(ds.inputs).double()
    grids = torch.as_tensor(ds.grids).double()
    y = torch.as_tensor(ds.targets).double()
    kl, mse = torch.nn.KLDivLoss(reduction="batchmean"), torch.nn.MSELoss()

    def trajectory(fast: bool) -> tuple[list[float], list[torch.Tensor]]:
        occ = copy.deepcopy(model.occ_net).double().train()
        pred = copy.deepcopy(model.pred_net).double().train()
        opt = torch.optim.AdamW(list(occ.parameters()) + list(pred.parameters()), lr=1e-3)
        losses = []
        for step in range(12):
            idx = torch.arange(16) + 16 * (step % 4)
            log_occ = occupancy_forward(occ, x[idx]) if fast else occ(x[idx])
            out = predict_forward(pred, x[idx], log_occ) if fast else pred(x[idx], log_occ)
            loss = kl(log_occ, grids[idx]) + mse(out, y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        return losses, [p.detach() for p in list(occ.parameters()) + list(pred.parameters())]

    (loss_a, w_a), (loss_b, w_b) = trajectory(False), trajectory(True)
    np.testing.assert_allclose(loss_b, loss_a, rtol=1e-9)
    for a, b in zip(w_a, w_b):
        torch.testing.assert_close(b, a, rtol=1e-7, atol=1e-8)  # pre-BatchNorm biases: noise
    # float32, through SurrogateModel.train: the same trajectory to Adam's float32 tolerance.
    slow = make(channels=channels, cfg={"training": {"epochs": 1, "batch_size": 16,
                                                     "fast_layers": False}})
    fast = make(channels=channels, cfg={"training": {"epochs": 1, "batch_size": 16}})
    for _ in range(4):
        a, b = slow.train(ds), fast.train(ds)
        assert a["occ_loss"] == pytest.approx(b["occ_loss"], rel=1e-5)
        assert a["pred_loss"] == pytest.approx(b["pred_loss"], rel=0.1)


def _reference_train(model, ds, *, max_loss=1e8):
    """One round of the training loop as it was before the losses were read once per epoch:
    ``float(loss)`` after every batch, divergence raised at once (fast layers, raw targets).
    Returns the loss entries of :meth:`SurrogateModel.train`."""
    from sasgen.surrogates.fast_train import occupancy_forward, predict_forward

    n = len(ds)
    x, y, grids = (torch.as_tensor(a) for a in (ds.inputs, ds.targets, ds.grids))
    occ_epochs, pred_epochs = model._epochs(n)
    kl, mse = torch.nn.KLDivLoss(reduction="batchmean"), torch.nn.MSELoss()
    out = {}

    def run(stage, epochs, opt, loss_of):
        for epoch in range(1, epochs + 1):
            losses = []
            for idx in model._batches(n):
                loss = loss_of(idx)
                value = float(loss.detach())
                if not np.isfinite(value) or value > max_loss:
                    raise SurrogateError(f"{stage} diverged (loss={value!r} at epoch {epoch})")
                losses.append(value)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
            out[f"{stage}_loss_first" if epoch == 1 else f"{stage}_loss"] = float(np.mean(losses))
        out.setdefault(f"{stage}_loss", out[f"{stage}_loss_first"])

    model.occ_net.train()
    run("occ", occ_epochs, model.occ_opt,
        lambda idx: kl(occupancy_forward(model.occ_net, x[idx]), grids[idx]))
    model.occ_net.eval()
    with torch.no_grad():
        grid_pred = model.occ_net(x)
    model.pred_net.train()
    run("pred", pred_epochs, model.pred_opt,
        lambda idx: mse(predict_forward(model.pred_net, x[idx], grid_pred[idx]), y[idx]))
    model._eval()
    return out


@pytest.mark.parametrize("channels", [1, 2])
def test_loss_curve_and_weights_as_with_a_read_per_batch(channels):
    """The losses are read from the device once per epoch (one synchronization, not one per
    batch): the same loss curve and the same weights, bit for bit, as reading every batch."""
    ds = dataset(n=70, channels=channels)  # 4 batches of 16 an epoch, 6 rows dropped
    a, b = make(channels=channels), make(channels=channels)
    got = a.train(ds)
    want = _reference_train(b, ds)
    for key, value in want.items():
        assert got[key] == value, key
    wa, wb = weights(a), weights(b)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert torch.equal(a.generator.get_state(), b.generator.get_state())


def test_divergence_in_a_later_epoch_is_reported_as_before():
    """An infinite batch loss first met in epoch 2 or later (a 1e30 target, infinite in the
    float32 MSE, in a row that epoch 1 drops): the same SurrogateError (loss and epoch) as when
    every batch was read, and the weights, optimizers and shuffling generator of before."""
    base = dataset(n=70)
    for row in range(len(base)):
        ds = SurrogateDataset(solution_dim=9, occupancy_channels=1)
        targets = base.targets.copy()
        targets[row, 1] = 1e30
        ds.add(base.inputs, base.grids, targets)
        try:
            _reference_train(make(), ds)
        except SurrogateError as exc:
            expected = str(exc)
        if "at epoch 1)" not in expected:
            break
    else:
        pytest.fail("no row is first met after epoch 1")
    model = make()
    before = model.state_dict(include_config=False)
    with pytest.raises(SurrogateError, match="diverged") as info:
        model.train(ds)
    assert str(info.value).startswith("surrogate downstream training ")
    assert expected.split("diverged ")[1] in str(info.value)  # (loss=inf at epoch k)
    after = model.state_dict(include_config=False)
    assert all(torch.equal(before["pred_net"][k], after["pred_net"][k]) for k in before["pred_net"])
    assert all(torch.equal(before["occ_net"][k], after["occ_net"][k]) for k in before["occ_net"])
    assert after["pred_opt"]["state"] == {} and after["occ_opt"]["state"] == {}
    assert torch.equal(before["generator"], after["generator"]) and model.rounds == 0


def test_all_finite_reads_every_weight_and_buffer():
    model = make()
    assert model._all_finite()
    with torch.no_grad():
        model.occ_net.layers[1].running_var[0] = float("inf")
    assert not model._all_finite()


def test_load_reads_to_the_cpu_and_keeps_adam_steps_there(tmp_path, monkeypatch):
    """model.pt is read onto the CPU (``map_location="cpu"``): the optimizers move their
    moments to the parameters and keep ``step`` on the CPU, whatever device the model is on."""
    ds = dataset(n=40)
    model = make()
    model.train(ds)
    model.save(tmp_path / "model.pt")
    seen = []
    real_load = torch.load
    monkeypatch.setattr(torch, "load", lambda *a, **k: seen.append(k) or real_load(*a, **k))
    back = make(seed=3).load(tmp_path / "model.pt")
    assert seen[0]["map_location"] == "cpu"
    for opt, net in ((back.occ_opt, back.occ_net), (back.pred_opt, back.pred_net)):
        dev = next(net.parameters()).device
        for slot in opt.state.values():
            assert slot["step"].device.type == "cpu"
            assert slot["exp_avg"].device == dev and slot["exp_avg_sq"].device == dev


def test_subpixel_index_is_cached_on_the_device():
    """The training forward's gather index is built once per device, not copied per step."""
    from sasgen.surrogates.fast_train import _subpixel_index

    cpu = torch.device("cpu")
    idx = _subpixel_index(8, 2, cpu)
    assert idx is _subpixel_index(8, 2, cpu) and idx.device == cpu
    with torch.inference_mode():
        assert not _subpixel_index(4, 3, cpu).is_inference()


def test_input_dtype_is_the_first_cast_of_the_inference_path():
    assert make().input_dtype == torch.float32
    assert make(cfg={"inference": {"dtype": "float64"}}).input_dtype == torch.float64
    assert make(cfg={"inference": {"dtype": "float64", "fast": False}}).input_dtype == torch.float32


def test_bf16_on_cuda_counts_native_support_only(monkeypatch):
    """``auto`` must not pick bfloat16 on a GPU that only emulates it."""
    from sasgen.surrogates.device import bf16_conv_supported

    calls = []
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported",
                        lambda including_emulation=True: calls.append(including_emulation)
                        or including_emulation)
    assert bf16_conv_supported("cuda") is False
    assert calls == [False]


def test_tf32_is_off_unless_asked_and_never_set_for_the_cpu():
    """float32 on CUDA means IEEE (`docs/surrogate.md` §2.5); ``inference.tf32`` is the named
    option. The switches are CUDA-only and process-wide: a CPU model leaves them alone."""
    from sasgen.config import surrogate_settings
    from sasgen.surrogates.device import set_cuda_float32_precision

    assert surrogate_settings()["inference"]["tf32"] is False
    with pytest.raises(ConfigError, match="surrogate.inference.tf32"):
        make(cfg={"inference": {"tf32": "maybe"}})
    conv, matmul = torch.backends.cudnn.conv, torch.backends.cuda.matmul
    old = conv.fp32_precision, matmul.fp32_precision
    try:
        set_cuda_float32_precision(tf32=False)
        assert (conv.fp32_precision, matmul.fp32_precision) == ("ieee", "ieee")
        make(cfg={"inference": {"tf32": True}}, device="cpu")
        assert (conv.fp32_precision, matmul.fp32_precision) == ("ieee", "ieee")
        set_cuda_float32_precision(tf32=True)
        assert (conv.fp32_precision, matmul.fp32_precision) == ("tf32", "tf32")
    finally:
        conv.fp32_precision, matmul.fp32_precision = old


STEP_CFG = {"training": {"steps": 7, "occ_steps": 3, "batch_size": 16, "new_share": 0.5}}


@pytest.mark.parametrize("n", [40, 400])
def test_fixed_steps_do_not_grow_with_the_dataset(n):
    """training.steps: exactly 7 predictor and 3 occupancy steps a retrain, at 40 rows as at
    400, reported step by step; the rows visited (the ETA's unit) follow."""
    model = make(cfg=STEP_CFG)
    seen = []
    out = model.train(dataset(n=n), on_step=lambda done, total: seen.append((done, total)))
    assert out["steps"] == 10
    assert seen == [(i, 10) for i in range(1, 11)]
    assert model.training_rows(n) == 16 * 10
    assert model.trained_rows == n


def test_fixed_step_batches_oversample_the_new_rows():
    """new_share=0.5 of batch 16: 8 rows drawn from the rows added since the last retrain
    (with replacement), 8 from shuffled passes over all rows, which visit every row once
    before any twice."""
    model = make(cfg=STEP_CFG)
    model.trained_rows = 50
    sampler = model._sampled_batches(60)
    batches = [next(sampler) for _ in range(7)]  # 7 x 8 = 56 <= 60: one pass, no repeat
    assert all(len(b) == 16 for b in batches)
    assert all(bool((b[8:] >= 50).all()) for b in batches)
    passed = torch.cat([b[:8] for b in batches])
    assert len(set(passed.tolist())) == len(passed)
    model.trained_rows = 60  # nothing new: the whole batch comes from all rows
    assert all(len(set(b.tolist())) == 16 for b in [next(model._sampled_batches(60))])


def test_fixed_steps_are_deterministic_and_resume_exactly():
    """Same seed, same weights; a model restored from a mid-run state_dict (trained_rows
    included) trains the next round as the uninterrupted one does."""
    a, b = make(cfg=STEP_CFG), make(cfg=STEP_CFG)
    a.train(dataset(n=40))
    b.train(dataset(n=40))
    assert all(torch.equal(v, weights(b)[k]) for k, v in weights(a).items())
    state = copy.deepcopy(a.state_dict())
    a.train(dataset(n=60))
    c = make(cfg=STEP_CFG)
    c.load_state_dict(state)
    assert c.trained_rows == 40
    c.train(dataset(n=60))
    assert all(torch.equal(v, weights(c)[k]) for k, v in weights(a).items())


@pytest.mark.parametrize("bad", [{"steps": 0}, {"occ_steps": -1}, {"new_share": 1.5}])
def test_fixed_step_settings_are_checked(bad):
    with pytest.raises(ConfigError, match="surrogate.training"):
        make(cfg={"training": bad})


HOLD_CFG = {"training": {"steps": 200, "occ_steps": 100, "batch_size": 16, "new_share": 0.5,
                         "holdout": 0.5, "holdout_every": 5, "holdout_patience": 2}}


def test_holdout_rows_stay_out_of_the_rounds_batches():
    """training.holdout=0.5: 5 of the 10 new rows held out; no batch of the round holds one,
    the oversampled part comes from the other new rows, the passes from all training rows."""
    model = make(cfg=HOLD_CFG)
    model.trained_rows = 50
    rows, held = model._holdout_split(60)
    assert len(held) == 5 and bool((held >= 50).all()) and len(rows) == 55
    assert not set(rows.tolist()) & set(held.tolist())
    sampler = model._sampled_batches(60, rows)
    batches = [next(sampler) for _ in range(20)]
    seen = torch.cat(batches)
    assert not set(seen.tolist()) & set(held.tolist())
    assert all(bool((b[8:] >= 50).all()) for b in batches)
    assert set(torch.cat([b[:8] for b in batches]).tolist()) == set(rows.tolist())
    model.trained_rows = 60  # nothing new: nothing held out, no early stopping
    assert model._holdout_split(60) is None


def test_early_stop_keeps_the_best_weights():
    """The rule: stop after `holdout_patience` checks in a row without a new best, and put the
    best check's weights back."""
    from sasgen.surrogates.model import _EarlyStop

    net = torch.nn.Linear(2, 1)
    stop = _EarlyStop(net, {"holdout_patience": 2})
    states = []
    for loss in [3.0, 2.0, 2.5, 2.6]:
        with torch.no_grad():
            net.weight.add_(1.0)
        states.append(net.weight.clone())
        done = stop.check(lambda: torch.tensor(loss))
    assert done and stop.bad == 2
    assert stop.finish() == 2.0
    assert torch.equal(net.weight, states[1])


def test_early_stopping_keeps_the_last_steps_optimizer_state_and_resumes_exactly():
    """Early stopping puts the best check's weights back, not the optimizers': AdamW's moments
    and step counts stay those of the last step taken. ``state_dict`` holds both, so a model
    restored from it (a checkpoint's resume) trains the next round exactly as the original."""
    ds = dataset(n=80, seed=1)
    ds.targets[:] = np.random.default_rng(1).normal(size=ds.targets.shape)
    model = make(cfg=HOLD_CFG)
    model.trained_rows = 40
    out = model.train(ds)
    assert out["pred_steps_taken"] < 200  # it stopped early
    steps = {int(s["step"]) for s in model.pred_opt.state_dict()["state"].values()}
    assert steps == {int(out["pred_steps_taken"])}  # the last step's, not the best check's
    twin = make(cfg=HOLD_CFG, seed=5)
    twin.load_state_dict(copy.deepcopy(model.state_dict()))
    ds.add(*synthetic(np.random.default_rng(2), 20, 9, 1))
    assert model.train(ds)["pred_steps_taken"] == twin.train(ds)["pred_steps_taken"]
    assert all(torch.equal(v, weights(twin)[k]) for k, v in weights(model).items())


def test_early_stopping_stops_before_the_cap_and_is_deterministic():
    """Targets that are noise: the held-out loss stops improving, so both networks stop
    before their caps at a check (every 5 steps); the same seed gives the same weights."""
    def noisy(seed):
        ds = dataset(n=80, seed=seed)
        ds.targets[:] = np.random.default_rng(seed).normal(size=ds.targets.shape)
        return ds

    outs, models = [], []
    for _ in range(2):
        m = make(cfg=HOLD_CFG)
        m.trained_rows = 40
        outs.append(m.train(noisy(1)))
        models.append(m)
    out = outs[0]
    assert out["holdout_rows"] == 20
    assert out["pred_steps_taken"] < 200 and out["pred_steps_taken"] % 5 == 0
    assert out["steps"] == out["occ_steps_taken"] + out["pred_steps_taken"]
    assert math.isfinite(out["pred_holdout_loss"]) and math.isfinite(out["occ_holdout_loss"])
    assert outs[0] == {**outs[1], "time_s": outs[0]["time_s"]}
    assert all(torch.equal(v, weights(models[1])[k]) for k, v in weights(models[0]).items())


@pytest.mark.parametrize("bad", [{"holdout": 0.2}, {"steps": 5, "holdout": 1.0},
                                 {"steps": 5, "holdout": 0.2, "holdout_every": 0}])
def test_holdout_settings_are_checked(bad):
    with pytest.raises(ConfigError, match="surrogate.training.holdout"):
        make(cfg={"training": bad})
