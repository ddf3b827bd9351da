"""SurrogateScorer: inner-loop values and batched Jacobians (`docs/algorithms.md` §5, §7)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from surrogate_helpers import (
    TELEOP_HI,
    TELEOP_LO,
    CollabLikeDomain,
    TeleopLikeDomain,
    finite_difference_jacobian,
    full_function,
    randomize_batchnorm,
)

from sasgen.surrogates import SurrogateModel, SurrogateScorer

F64 = {"inference": {"dtype": "float64", "jacobian_dtype": "float64"}}


def model_for(domain, cfg=None, seed=0):
    model = SurrogateModel(
        solution_dim=domain.solution_dim,
        occupancy_channels=domain.occupancy_channels,
        objective_norm=domain.objective_norm,
        cfg=cfg,
        device="cpu",
        seed=seed,
    )
    randomize_batchnorm(model.occ_net, model.pred_net, seed=seed)
    model.rebuild_fast()
    return model


def raw_batch(domain, n, seed=0):
    rng = np.random.default_rng(seed)
    if isinstance(domain, TeleopLikeDomain):
        lo, hi = np.array(TELEOP_LO), np.array(TELEOP_HI)
        return rng.uniform(lo - 0.05, hi + 0.05, size=(n, 9))  # some rows outside the box
    return rng.uniform(-0.2, 0.9, size=(n, domain.solution_dim))


@pytest.mark.parametrize("domain", [TeleopLikeDomain(), CollabLikeDomain(9), CollabLikeDomain(11)])
def test_score_values(domain):
    model = model_for(domain)
    scorer = SurrogateScorer(model, domain)
    raw = raw_batch(domain, 12)
    obj, meas, finite = scorer.score(raw)
    extra_dim = 0 if isinstance(domain, TeleopLikeDomain) else 3
    assert obj.shape == (12,) and meas.shape == (12, 2 + extra_dim) and finite.all()
    x = torch.as_tensor(raw)
    y = model.predict(domain.surrogate_input(raw.copy()))
    reg = domain.surrogate_regularization(x.clone()).numpy()
    np.testing.assert_allclose(obj, y[:, 0] - reg, atol=1e-6)
    np.testing.assert_allclose(meas[:, :2], y[:, 1:3], atol=1e-6)
    np.testing.assert_allclose(meas[:, 2:], domain.surrogate_extra_measures(x).numpy(), atol=1e-12)
    assert raw[0, 0] != 0  # the caller's array was not zeroed in place


@pytest.mark.parametrize("domain", [TeleopLikeDomain(), CollabLikeDomain(9), CollabLikeDomain(11)])
def test_jacobian_matches_finite_differences(domain):
    scorer = SurrogateScorer(model_for(domain, F64), domain)
    raw = raw_batch(domain, 5, seed=1)
    obj, meas, jac, finite = scorer.score_with_jacobian(raw)
    assert jac.shape == (5, 1 + scorer.measure_dim, domain.solution_dim) and finite.all()
    base = full_function(scorer, raw)
    np.testing.assert_allclose(obj, base[:, 0], atol=1e-10)
    np.testing.assert_allclose(meas, base[:, 1:], atol=1e-10)
    fd = finite_difference_jacobian(scorer, raw, jac.shape)
    np.testing.assert_allclose(jac, fd, atol=1e-5, rtol=1e-4)
    if isinstance(domain, CollabLikeDomain):
        # The network never sees the dead entries; only reg depends on entry 0.
        assert np.all(jac[:, 1:3, [0, 3, 6]] == 0)
        np.testing.assert_allclose(jac[:, 0, 0], -0.1 * np.cos(raw[:, 0]), atol=1e-8)


def test_jacobian_rows_are_independent():
    domain = CollabLikeDomain(9)
    scorer = SurrogateScorer(model_for(domain, F64, seed=2), domain)
    raw = raw_batch(domain, 8, seed=3)
    _, _, jac, _ = scorer.score_with_jacobian(raw)
    for i in (0, 5):
        _, _, single, _ = scorer.score_with_jacobian(raw[i : i + 1])
        np.testing.assert_allclose(jac[i], single[0], atol=1e-10)


def test_float32_fast_path_close_to_float64():
    domain = TeleopLikeDomain()
    fast = SurrogateScorer(model_for(domain, {"inference": {"dtype": "float32"}}), domain)
    exact = SurrogateScorer(model_for(domain, F64), domain)
    raw = raw_batch(domain, 40, seed=4)
    a, b = fast.score(raw), exact.score(raw)
    np.testing.assert_allclose(a.objective, b.objective, atol=1e-4)
    np.testing.assert_allclose(a.measures, b.measures, atol=1e-4)
    ja = fast.score_with_jacobian(raw[:8]).jacobian
    jb = exact.score_with_jacobian(raw[:8]).jacobian
    np.testing.assert_allclose(ja, jb, atol=1e-3, rtol=1e-3)


def test_nonfinite_rows_are_masked_not_raised():
    domain = CollabLikeDomain(9)
    model = model_for(domain, {"inference": {"dtype": "float32"}})
    scorer = SurrogateScorer(model, domain)
    raw = raw_batch(domain, 6, seed=5)
    raw[2, 4] = np.inf
    res = scorer.score(raw)
    assert res.finite.tolist() == [True, True, False, True, True, True]
    jres = scorer.score_with_jacobian(raw)
    assert jres.finite.tolist() == [True, True, False, True, True, True]
    # A broken model (NaN weight) gives an all-False mask.
    with torch.no_grad():
        model.pred_net.head.weight[0, 0] = float("nan")
    model.rebuild_fast()
    assert not scorer.score(raw).finite.any()
    assert not scorer.score_with_jacobian(raw).finite.any()


def test_empty_batch():
    domain = CollabLikeDomain(9)
    scorer = SurrogateScorer(model_for(domain), domain)
    empty = np.zeros((0, 9))
    res = scorer.score(empty)
    assert res.objective.shape == (0,) and res.measures.shape == (0, 5)
    jres = scorer.score_with_jacobian(empty)
    assert jres.jacobian.shape == (0, 6, 9) and jres.finite.shape == (0,)


def test_jacobian_includes_the_target_standardization():
    """With standardized targets the scorer sees de-standardized outputs, and the Jacobian
    carries the per-output scale (finite differences of the scored function)."""
    domain = TeleopLikeDomain()
    model = model_for(domain, F64)
    model.target_shift = torch.tensor([0.5, 0.1, 0.05])
    model.target_scale = torch.tensor([0.2, 0.03, 0.004])
    scorer = SurrogateScorer(model, domain)
    raw = raw_batch(domain, 4, seed=2)
    obj, meas, jac, finite = scorer.score_with_jacobian(raw)
    base = full_function(scorer, raw)
    np.testing.assert_allclose(np.concatenate([obj[:, None], meas], axis=1), base, atol=1e-10)
    fd = finite_difference_jacobian(scorer, raw, jac.shape)
    np.testing.assert_allclose(jac, fd, atol=1e-6, rtol=1e-4)
    # The measure rows are the raw network's rows times the scale.
    model.target_shift = model.target_scale = None
    _, _, raw_jac, _ = scorer.score_with_jacobian(raw)
    np.testing.assert_allclose(jac[:, 1], raw_jac[:, 1] * 0.03, rtol=1e-6, atol=1e-12)


def _two_grid_net(dtype):
    from sasgen.surrogates.fast_infer import FastSurrogateNet

    model = model_for(CollabLikeDomain(9), seed=3)
    return FastSurrogateNet.from_eager(occ=model.occ_net, pred=model.pred_net, dtype=dtype,
                                       channels_last=True)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("under", [False, True])
def test_branch_free_grid_lse_is_the_cpu_branch(dtype, under):
    """Off the CPU the two-grid log-sum-exp picks its exact fallback with torch.where instead
    of a branch on the data (a host-device synchronization): the same values, and the same
    gradients, with no NaN from the unpicked form, whether a grid underflows or not."""
    net = _two_grid_net(dtype)
    gen = torch.Generator().manual_seed(0)
    z0 = torch.randn(5, 8, 16, 16, generator=gen, dtype=dtype)
    if under:
        z0[3, 4:] -= 2000.0  # grid 1 of row 3 far below grid 0: exp underflows to 0
    outs = []
    for branch_free in (False, True):
        z = z0.clone().contiguous(memory_format=torch.channels_last).requires_grad_(True)
        lse = net._grid_lse(z, branch_free=branch_free)
        (grad,) = torch.autograd.grad(lse.sum(), z)
        outs.append((lse.detach(), grad))
    (a, ga), (b, gb) = outs
    assert torch.equal(a, b) and torch.equal(ga, gb)
    assert torch.isfinite(a).all() and torch.isfinite(ga).all()
    exact = torch.logsumexp(z0.view(5, 2, -1), 2)
    torch.testing.assert_close(a, exact, rtol=1e-6 if dtype == torch.float32 else 1e-12, atol=0)


def test_jacobian_comes_to_the_host_in_one_copy_with_the_same_values():
    from sasgen.surrogates.scoring import _to_host

    gen = torch.Generator().manual_seed(1)
    values = torch.randn(4, 3, generator=gen)
    for jac_dtype in (torch.float32, torch.float64):
        jac = torch.randn(3, 4, 7, generator=gen, dtype=jac_dtype).transpose(0, 1)
        v, j = _to_host(values, jac)
        assert v.dtype == j.dtype == torch.float64
        assert torch.equal(v, values.double()) and torch.equal(j, jac.double())


def test_collab_input_mask_is_a_cached_tensor_that_autograd_may_save():
    """zero_dead multiplies by a mask built once per dim / dtype / device (indexing a GPU
    tensor with a list would synchronize per call); built first under inference_mode (the
    scorer's values), it still serves the Jacobian's autograd afterwards."""
    from sasgen.domains.collab.scenario import DEAD_INDICES, zero_dead

    with torch.inference_mode():
        zero_dead(torch.ones(2, 11, dtype=torch.float32))
    x = torch.randn(3, 11, dtype=torch.float32, requires_grad=True)
    y = zero_dead(x * 1.0)
    reference = x.detach().clone()
    reference[:, list(DEAD_INDICES)] = 0.0
    assert torch.equal(y.detach(), reference)
    (grad,) = torch.autograd.grad(y.sum(), x)
    live = torch.ones(3, 11)
    live[:, list(DEAD_INDICES)] = 0.0
    assert torch.equal(grad, live)
    np.testing.assert_array_equal(zero_dead(x.detach().numpy()), reference.numpy())
