"""The CUDA path (skipped without a GPU): training, inference, Jacobians, files and runs across
devices, float32 precision and host-device synchronizations.

Run on a GPU machine with ``benchmarks/cuda_check.sh``. Tolerances against the CPU
(`docs/surrogate.md` §2.5): float32 is IEEE float32 on the GPU as on the CPU, so the two differ
only in the order of float32 sums (:data:`IEEE`); with ``surrogate.inference.tf32`` every
convolution and matmul rounds its inputs to 10 mantissa bits (:data:`TF32`, log-probabilities
near -7 in steps of ~4e-3).
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
import torch
from surrogate_helpers import CollabLikeDomain, TeleopLikeDomain, randomize_batchnorm, synthetic

from sasgen.surrogates import SurrogateDataset, SurrogateModel, SurrogateScorer

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")

GPU = "cuda"  # the device under test
IEEE = {"rtol": 1e-4, "atol": 2e-5}  # float32 on both devices, other summation orders
TF32 = {"rtol": 5e-2, "atol": 5e-2}  # TF32 convolutions / matmuls on the GPU
JAC32 = {"rtol": 1e-3}  # float32 Jacobians (+ atol 1e-4 of the largest entry)
JAC64 = {"rtol": 1e-9}  # float64 Jacobians (+ atol 1e-10 of the largest entry)


def _model(device: str, channels: int = 1, cfg: dict | None = None, dim: int = 9) -> SurrogateModel:
    cfg = {"training": {"epochs": 2, "batch_size": 16}, **(cfg or {})}
    return SurrogateModel(solution_dim=dim, occupancy_channels=channels, objective_norm=10.0,
                          cfg=cfg, device=device, seed=0)


def _dataset(n: int = 64, channels: int = 1, dim: int = 9, seed: int = 0) -> SurrogateDataset:
    ds = SurrogateDataset(solution_dim=dim, occupancy_channels=channels)
    ds.add(*synthetic(np.random.default_rng(seed), n, dim, channels))
    return ds


def _randomized(channels: int, cfg: dict | None = None, dim: int = 9) -> SurrogateModel:
    """A CPU model with non-trivial BatchNorm statistics (the untrained nets are near-linear)."""
    model = _model("cpu", channels, cfg, dim)
    randomize_batchnorm(model.occ_net, model.pred_net, seed=1)
    model.rebuild_fast()
    return model


def _on(model: SurrogateModel, device: str) -> SurrogateModel:
    """An independent copy of ``model`` (weights, optimizers, generator) on ``device``."""
    return pickle.loads(pickle.dumps(model)).to(device)


def _syncs(fn, *args, **kwargs):
    """``(number of host-device synchronizations, result)`` of one call (sync debug mode)."""
    torch.cuda.synchronize()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        torch.cuda.set_sync_debug_mode("warn")
        try:
            out = fn(*args, **kwargs)
        finally:
            torch.cuda.set_sync_debug_mode("default")
    return sum("synchroniz" in str(w.message) for w in caught), out


def _raw(domain, n: int = 24, seed: int = 2) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.2, 0.9, size=(n, domain.solution_dim))


# ---------------------------------------------------------------------------------- precision


def _tf32_flags() -> tuple[str, str]:
    return torch.backends.cudnn.conv.fp32_precision, torch.backends.cuda.matmul.fp32_precision


@pytest.mark.parametrize("channels", [1, 2])
def test_float32_is_ieee_and_matches_the_cpu(channels):
    """Default: IEEE float32 convolutions and matmuls; teleop (1 grid, early fusion) and collab
    (2 grids, late fusion) predict as on the CPU to float32 summation order."""
    cpu = _model("cpu", channels)
    ds = _dataset(channels=channels)
    cpu.train(ds)
    gpu = _on(cpu, GPU)
    assert _tf32_flags() == ("ieee", "ieee")
    assert gpu.pred_net.fusion == ("early" if channels == 1 else "late")
    np.testing.assert_allclose(gpu.predict(ds.inputs), cpu.predict(ds.inputs), **IEEE)
    np.testing.assert_allclose(gpu.predict_eager(ds.inputs), cpu.predict_eager(ds.inputs), **IEEE)


@pytest.mark.parametrize("channels", [1, 2])
def test_tf32_is_a_named_option(channels):
    cfg = {"inference": {"tf32": True}}
    cpu = _model("cpu", channels, cfg)
    ds = _dataset(channels=channels)
    cpu.train(ds)
    gpu = _on(cpu, GPU)
    assert _tf32_flags() == ("tf32", "tf32")
    tf32 = gpu.predict(ds.inputs)
    np.testing.assert_allclose(tf32, cpu.predict(ds.inputs), **TF32)
    ieee = _model(GPU, channels)  # an IEEE model puts float32 back to IEEE
    assert _tf32_flags() == ("ieee", "ieee")
    ieee.load_state_dict(gpu.state_dict())
    moved = np.abs(ieee.predict(ds.inputs) - cpu.predict(ds.inputs)).max()
    print(f"max |GPU - CPU|: TF32 {np.abs(tf32 - cpu.predict(ds.inputs)).max():.2e}, "
          f"IEEE {moved:.2e}")


def test_bf16_auto_only_with_native_support():
    from sasgen.surrogates.device import bf16_conv_supported

    native = torch.cuda.is_bf16_supported(including_emulation=False)
    assert bf16_conv_supported("cuda") == native
    auto = _model(GPU, cfg={"inference": {"dtype": "auto"}})
    assert auto.conv_dtype == (torch.bfloat16 if native else torch.float32)
    ds = _dataset()
    auto.train(ds)
    assert np.isfinite(auto.predict(ds.inputs)).all()


# ---------------------------------------------------------------------------------- scoring


DOMAINS = [TeleopLikeDomain(), CollabLikeDomain(9), CollabLikeDomain(11)]
JAC_DTYPES = ["float32", "float64"]


@pytest.mark.parametrize("jac_dtype", JAC_DTYPES)
@pytest.mark.parametrize("domain", DOMAINS, ids=["teleop", "collab", "collab_human"])
def test_scores_and_jacobians_match_the_cpu(domain, jac_dtype):
    cfg = {"inference": {"jacobian_dtype": jac_dtype}}
    cpu = _randomized(domain.occupancy_channels, cfg, domain.solution_dim)
    gpu = _on(cpu, GPU)
    assert gpu.pred_net.fusion == ("early" if domain.occupancy_channels == 1 else "late")
    a, b = SurrogateScorer(cpu, domain), SurrogateScorer(gpu, domain)
    raw = _raw(domain)
    sa, sb = a.score(raw), b.score(raw)
    np.testing.assert_allclose(sb.objective, sa.objective, **IEEE)
    np.testing.assert_allclose(sb.measures, sa.measures, **IEEE)
    ja, jb = a.score_with_jacobian(raw), b.score_with_jacobian(raw)
    assert jb.finite.all() and (jb.finite == ja.finite).all()
    tol, scale = (JAC32, 1e-4) if jac_dtype == "float32" else (JAC64, 1e-10)
    atol = scale * float(np.abs(ja.jacobian).max())
    np.testing.assert_allclose(jb.jacobian, ja.jacobian, atol=atol, **tol)
    np.testing.assert_allclose(jb.objective, ja.objective, **IEEE)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_two_grid_log_sum_exp_is_branch_free_with_the_cpu_values(dtype):
    """Where one grid underflows, the GPU takes the exact fallback by torch.where, as the CPU
    does by a branch; the same values and finite gradients."""
    from sasgen.surrogates.fast_infer import FastSurrogateNet

    cpu = _randomized(2)
    net, gnet = (FastSurrogateNet.from_eager(occ=cpu.occ_net, pred=cpu.pred_net, dtype=dtype,
                                             channels_last=True) for _ in range(2))
    gnet.to(GPU)
    z = torch.randn(5, 8, 16, 16, dtype=dtype, generator=torch.Generator().manual_seed(0))
    z[3, 4:] -= 2000.0
    want = net._grid_lse(z.contiguous(memory_format=torch.channels_last))
    zg = z.to(GPU).contiguous(memory_format=torch.channels_last).requires_grad_(True)
    got = gnet._grid_lse(zg)
    (grad,) = torch.autograd.grad(got.sum(), zg)
    assert torch.isfinite(grad).all()
    torch.testing.assert_close(got.detach().cpu(), want, rtol=1e-6, atol=1e-5)


# ---------------------------------------------------------------------------------- syncs


@pytest.mark.parametrize("domain", DOMAINS[:2], ids=["teleop", "collab"])
def test_one_synchronization_per_scorer_call(domain):
    """The copy of the results back is the only synchronization: inputs cross without waiting,
    values and Jacobian come back in one copy, the two-grid log-softmax is branch-free and the
    collab input mask lives on the GPU."""
    gpu = _on(_randomized(domain.occupancy_channels, dim=domain.solution_dim), GPU)
    scorer = SurrogateScorer(gpu, domain)
    raw = _raw(domain, 36)
    scorer.score(raw), scorer.score_with_jacobian(raw)  # warm-up: folded nets, cached masks
    n_score, _ = _syncs(scorer.score, raw)
    n_jac, _ = _syncs(scorer.score_with_jacobian, raw)
    print(f"syncs: score {n_score}, score_with_jacobian {n_jac}")
    assert n_score <= 1 and n_jac <= 1


def test_training_synchronizes_once_per_epoch_not_per_step():
    """Losses are read once per epoch (per network); nothing in an optimizer step waits."""
    ds = _dataset(n=256)  # 16 batches an epoch
    _model(GPU).train(ds)  # warm-up (cuDNN / cuBLAS handles)
    counts = {}
    for epochs in (1, 3):
        model = _model(GPU, cfg={"training": {"epochs": epochs, "batch_size": 16}})
        counts[epochs], out = _syncs(model.train, ds)
        assert np.isfinite(out["pred_loss"])
    print(f"syncs per round: {counts}")
    assert counts[3] - counts[1] <= 2 * 2  # 2 more epochs x 2 networks, not x 16 batches


@pytest.mark.parametrize("algo, max_syncs", [("dsas", 2), ("sas", 1)])
@pytest.mark.parametrize("domain_name", ["teleop", "collab1"])
def test_syncs_per_inner_iteration(algo, max_syncs, domain_name):
    """The real inner step (pyribs scheduler + scorer): one synchronization per scorer call,
    i.e. 2 per DSAS iteration (values + Jacobian, then values) and 1 per SAS iteration."""
    from support import compose_config
    from surrogate_helpers import random_grids

    from sasgen.algorithms.surrogate_assisted import SurrogateAssistedSearch
    from sasgen.domains import build_domain

    cfg = compose_config([f"algo={algo}", f"domain={domain_name}", f"device={GPU}",
                          "surrogate.training.epochs=2"])
    domain = build_domain(cfg.domain)
    search = SurrogateAssistedSearch(domain=domain, algo_cfg=cfg.algo, surrogate_cfg=cfg.surrogate,
                                     budget=1000, seed=0, device=GPU)
    rng = np.random.default_rng(1)
    raw = domain.sample_uniform(rng, 128)
    y = np.column_stack([rng.uniform(0, 1, 128), rng.uniform(0, 1, 128), rng.uniform(0, 1, 128)])
    search.dataset.add(domain.surrogate_input(raw.copy()),
                       random_grids(rng, 128, domain.occupancy_channels), y)
    search.model.train(search.dataset)
    scorer = SurrogateScorer(search.model, domain)
    sched = search._make_scheduler()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*was empty before adding solutions.*")
        for _ in range(3):
            search._inner_step(sched, scorer)
        counts = [_syncs(search._inner_step, sched, scorer)[0] for _ in range(5)]
    print(f"{algo} {domain_name} syncs per inner iteration: {counts}")
    assert max(counts) <= max_syncs


# ---------------------------------------------------------------------------------- training


def test_training_after_a_move_to_cuda():
    """A model trained on the CPU, moved to the GPU, trains on there like its CPU twin: the same
    batches (the shuffling generator stays on the CPU), Adam moments on the GPU and its step
    counters on the CPU, losses to float32 tolerance (Adam turns float32 noise in gradients
    that are truly 0, the biases before a BatchNorm, into full steps; see test_fast_layers_*)."""
    for channels in (1, 2):
        ds = _dataset(channels=channels)
        cpu = _model("cpu", channels)
        cpu.train(ds)
        gpu = _on(cpu, GPU)
        a, b = cpu.train(ds), gpu.train(ds)
        assert torch.equal(cpu.generator.get_state(), gpu.generator.get_state())
        assert b["occ_loss"] == pytest.approx(a["occ_loss"], rel=1e-3)
        assert b["pred_loss"] == pytest.approx(a["pred_loss"], rel=0.1)
        for opt in (gpu.occ_opt, gpu.pred_opt):
            for slot in opt.state.values():
                assert slot["step"].device.type == "cpu"
                assert slot["exp_avg"].device.type == GPU and slot["exp_avg_sq"].device.type == GPU
        assert all(p.device.type == GPU for p in gpu.pred_net.parameters())
        np.testing.assert_allclose(gpu.predict(ds.inputs), cpu.predict(ds.inputs), atol=0.1)


def test_cuda_trains_predicts_and_moves_to_cpu(tmp_path):
    ds = _dataset()
    gpu = _model(GPU)
    out = gpu.train(ds)
    assert np.isfinite(out["pred_loss"])
    pred = gpu.predict(ds.inputs)
    scorer = SurrogateScorer(gpu, TeleopLikeDomain())
    obj, meas, jac, finite = scorer.score_with_jacobian(ds.inputs[:8].astype(np.float64))
    assert finite.all() and jac.shape == (8, 3, 9)
    gpu.save(tmp_path / "model.pt")
    cpu = _model("cpu").load(tmp_path / "model.pt")
    np.testing.assert_allclose(cpu.predict(ds.inputs), pred, **IEEE)
    cpu.save(tmp_path / "cpu.pt")
    back = _model(GPU).load(tmp_path / "cpu.pt")
    np.testing.assert_allclose(back.predict(ds.inputs), pred, **IEEE)
    for opt in (back.occ_opt, back.pred_opt):  # read to the CPU, then moved: step stays there
        for slot in opt.state.values():
            assert slot["step"].device.type == "cpu" and slot["exp_avg"].device.type == GPU
    assert np.isfinite(back.train(ds)["pred_loss"])


def test_checkpoint_pickle_moves_between_cuda_and_cpu():
    """A model pickled on the GPU (as in checkpoint.pkl) unpickles device-free, resumes on the
    CPU with the same predictions and continued training, and moves back to the GPU."""
    ds = _dataset()
    gpu = _model(GPU)
    gpu.train(ds)
    restored = pickle.loads(pickle.dumps(gpu))
    assert restored.device.type == GPU
    cpu = restored.to("cpu")
    np.testing.assert_allclose(cpu.predict(ds.inputs), gpu.predict(ds.inputs), **IEEE)
    assert np.isfinite(cpu.train(ds)["pred_loss"])
    back = pickle.loads(pickle.dumps(cpu)).to(GPU)
    np.testing.assert_allclose(back.predict(ds.inputs), cpu.predict(ds.inputs), **IEEE)
    assert all(p.device.type == GPU for p in back.pred_net.parameters())
    for slot in back.pred_opt.state.values():
        assert all(v.device.type == GPU for k, v in slot.items() if torch.is_tensor(v) and k != "step")


# ---------------------------------------------------------------------------------- runs


_TINY = ["algo.num_emitters=1", "algo.batch_size=4", "algo.inner_itrs=2", "algo.initial_sols=10",
         "surrogate.training.epochs=2", "domain=teleop", "budget=40", "seed=5", "progress=false",
         "tracking.enabled=false", "eval.isolation=none"]


@pytest.mark.parametrize("first, then", [("cpu", GPU), (GPU, "cpu")])
def test_run_resumes_on_the_other_device_through_load_state_dict(tmp_path, first, then):
    """A DSAS run checkpointed on one device resumes on the other (``resume=<dir> device=…``:
    ``SurrogateAssistedSearch.load_state_dict`` moves the surrogate) and completes its budget."""
    from support import compose_config, interrupted_run

    from sasgen.run import run

    run_dir = tmp_path / "killed"
    cfg = compose_config(["algo=dsas", *_TINY, f"device={first}"])
    assert interrupted_run(cfg, run_dir, iterations=2).model.device.type == first
    resumed = run(compose_config(["algo=dsas", *_TINY, f"device={then}", f"resume={run_dir}"]),
                  output_dir=tmp_path / "unused").algorithm
    assert resumed.evals == 40 and resumed.model.device.type == then
    assert all(p.device.type == then for p in resumed.model.pred_net.parameters())
    for slot in resumed.model.pred_opt.state.values():
        assert slot["step"].device.type == "cpu" and slot["exp_avg"].device.type == then
    assert resumed.final_archive.stats.num_elites > 0


def test_device_auto_picks_the_gpu(tmp_path):
    from support import compose_config

    from sasgen.run import run
    from sasgen.surrogates import resolve_device

    assert resolve_device("auto").type == GPU
    assert _model("auto").device.type == GPU
    result = run(compose_config(["algo=sas", *_TINY, "device=auto"]), output_dir=tmp_path / "run")
    assert result.algorithm.evals == 40
    assert result.algorithm.model.device.type == GPU
