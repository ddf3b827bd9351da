"""The surrogate over any number of measures: ``1 + M`` outputs sized from the domain.

The paper's domains have two measures (3 outputs, unchanged: ``tests/test_equivalence.py``);
here a three-measure and a one-measure domain (``measure_domains.py``) train, predict, score,
save and load their own width, and run SAS / DSAS end to end.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
import torch
from measure_domains import OneMeasureDomain, ThreeMeasureDomain, build, domain_config
from omegaconf import OmegaConf, open_dict
from surrogate_helpers import (
    PAPER_ARCH,
    CollabLikeDomain,
    finite_difference_jacobian,
    full_function,
    mlp_net,
    occ_net,
    pred_net,
    randomize_batchnorm,
)

from sasgen.config import ConfigError
from sasgen.surrogates import (
    FastSurrogateNet,
    SurrogateDataset,
    SurrogateError,
    SurrogateModel,
    SurrogateScorer,
)
from sasgen.surrogates.networks import MLPNet, PredictNet

FAST_TRAIN = {"training": {"epochs": 25, "batch_size": 16, "lr": 3e-3}}
F64 = {"inference": {"dtype": "float64", "jacobian_dtype": "float64"}}


def model_for(domain, cfg=FAST_TRAIN, seed=0, **kwargs):
    return SurrogateModel(solution_dim=domain.solution_dim,
                          occupancy_channels=domain.occupancy_channels,
                          objective_norm=domain.objective_norm, cfg=cfg, device="cpu", seed=seed,
                          num_measures=kwargs.pop("num_measures", len(domain.measures)), **kwargs)


def domain_dataset(domain, n=64, seed=0):
    """``n`` real evaluations of uniform samples, as the outer loop adds them."""
    raw = domain.sample_uniform(np.random.default_rng(seed), n)
    results = [domain.evaluate(s, seed=0) for s in raw]
    ds = SurrogateDataset(solution_dim=domain.solution_dim,
                          occupancy_channels=domain.occupancy_channels,
                          num_measures=len(domain.measures))
    assert ds.add_results(domain, raw, results) == n
    return raw, results, ds


# ---------------------------------------------------------------------------------- networks


@pytest.mark.parametrize("fusion, channels", [("early", 1), ("late", 2)])
@pytest.mark.parametrize("outputs", [2, 3, 4, 6])
def test_predictor_head_width(fusion, channels, outputs):
    net = PredictNet.from_config({**PAPER_ARCH["predictor"], "fusion": fusion}, solution_dim=9,
                                 channels=channels, num_outputs=outputs).eval()
    occ = torch.log_softmax(torch.randn(5, channels, 32 * 32), dim=2).reshape(5, channels, 32, 32)
    assert net(torch.randn(5, 9), occ).shape == (5, outputs)
    assert net.head.out_features == outputs


def test_paper_width_is_the_default_bit_for_bit():
    """Two measures build exactly the nets (and initial weights) of the paper's surrogate."""
    a = SurrogateModel(solution_dim=9, occupancy_channels=2, objective_norm=100.0, device="cpu",
                       seed=5)
    b = SurrogateModel(solution_dim=9, occupancy_channels=2, objective_norm=100.0, device="cpu",
                       seed=5, num_measures=2)
    assert a.num_outputs == b.num_outputs == 3
    for key in ("pred_net", "occ_net"):
        sa, sb = a.state_dict()[key], b.state_dict()[key]
        assert sa.keys() == sb.keys()
        for k in sa:
            assert torch.equal(sa[k], sb[k]), k
    assert pred_net(solution_dim=9, channels=1).head.out_features == 3
    assert mlp_net(solution_dim=11).head.out_features == 3


@pytest.mark.parametrize("kind", ["occupancy", "mlp"])
def test_fast_net_matches_eager_for_four_outputs(kind):
    torch.manual_seed(0)
    if kind == "occupancy":
        occ = occ_net(solution_dim=4, channels=1).double()
        pred = PredictNet.from_config(PAPER_ARCH["predictor"], solution_dim=4, channels=1,
                                      num_outputs=4).double()
        nets = (occ, pred)
    else:
        occ, pred = None, MLPNet.from_config(PAPER_ARCH["mlp"], solution_dim=4,
                                              num_outputs=4).double()
        nets = (pred,)
    randomize_batchnorm(*nets)
    for n in nets:
        n.eval()
    fast = FastSurrogateNet.from_eager(occ=occ, pred=pred, dtype=torch.float64)
    x = torch.rand(7, 4, dtype=torch.float64)
    with torch.no_grad():
        ref = pred(x, occ(x)) if occ is not None else pred(x)
        got = fast(x)
    assert got.shape == (7, 4)
    torch.testing.assert_close(got, ref, atol=1e-10, rtol=1e-10)


def test_no_measures_is_refused():
    with pytest.raises(ValueError, match="at least one measure"):
        SurrogateModel(solution_dim=4, occupancy_channels=1, objective_norm=1.0, device="cpu",
                       num_measures=0)
    with pytest.raises(ValueError, match="at least one measure"):
        SurrogateDataset(solution_dim=4, occupancy_channels=1, num_measures=0)


# ---------------------------------------------------------------------------------- dataset


def test_dataset_holds_every_final_measure(tmp_path):
    domain = build(ThreeMeasureDomain)
    raw, results, ds = domain_dataset(domain, n=10)
    assert ds.targets.shape == (10, 4) and ds.num_outputs == 4
    np.testing.assert_allclose(ds.targets[:, 1:], np.stack([r.measures for r in results]),
                               rtol=1e-6)
    np.testing.assert_allclose(ds.targets[:, 0],
                               [r.search_objective / domain.objective_norm for r in results],
                               rtol=1e-6)
    ds.save(tmp_path / "d.npz")
    back = SurrogateDataset.load(tmp_path / "d.npz")
    assert back.num_measures == 3
    np.testing.assert_array_equal(back.targets, ds.targets)
    assert pickle.loads(pickle.dumps(ds)).num_measures == 3
    with pytest.raises(ValueError, match="num_measures"):
        SurrogateDataset(solution_dim=4, occupancy_channels=1).load_state_dict(ds.state_dict())
    # A state from before the count was recorded: the targets' width says it.
    old = {k: v for k, v in ds.state_dict().items() if k != "num_measures"}
    other = SurrogateDataset(solution_dim=4, occupancy_channels=1, num_measures=3)
    other.load_state_dict(old)
    assert len(other) == 10
    # Results that disagree with the declared count are refused, naming the counts.
    two = SurrogateDataset(solution_dim=4, occupancy_channels=1)
    with pytest.raises(ValueError, match="3 measures, the surrogate dataset 2"):
        two.add_results(domain, raw, results)


# ---------------------------------------------------------------------------------- the model


@pytest.mark.parametrize("cls, kind", [(ThreeMeasureDomain, "occupancy"),
                                       (ThreeMeasureDomain, "mlp"),
                                       (OneMeasureDomain, "occupancy")])
def test_model_trains_and_predicts_every_measure(cls, kind):
    domain = build(cls)
    m = len(domain.measures)
    raw, _, ds = domain_dataset(domain)
    model = model_for(domain, cfg={**FAST_TRAIN, "model": kind})
    assert model.num_outputs == 1 + m
    out = model.train(ds)
    assert out["pred_loss"] < 0.5 * out["pred_loss_first"]
    pred = model.predict(domain.surrogate_input(raw.copy()))
    assert pred.shape == (len(raw), 1 + m) and np.isfinite(pred).all()
    np.testing.assert_allclose(pred, model.predict_eager(raw), atol=1e-4)
    assert model.predict(np.zeros((0, 4))).shape == (0, 1 + m)
    # The measures are learned, not only the objective: better than the mean on the data.
    err = np.mean((pred - ds.targets) ** 2, axis=0)
    assert np.all(err[1:] < np.var(ds.targets, axis=0)[1:])


def test_model_refuses_a_dataset_of_another_width():
    domain = build(ThreeMeasureDomain)
    _, _, ds = domain_dataset(domain, n=8)
    model = model_for(domain, num_measures=2)
    with pytest.raises(ValueError, match="the dataset has 3 measures, the model predicts 2"):
        model.train(ds)


def test_save_load_and_pickle_keep_the_width(tmp_path):
    domain = build(ThreeMeasureDomain)
    raw, _, ds = domain_dataset(domain, n=40)
    model = model_for(domain, cfg={"training": {"epochs": 3, "batch_size": 16,
                                                "standardize_targets": True}})
    model.train(ds)
    expected = model.predict(raw)
    state = model.state_dict()
    assert state["num_measures"] == 3 and state["pred_net"]["head.weight"].shape[0] == 4

    model.save(tmp_path / "model.pt")
    loaded = model_for(domain, cfg=model.cfg, seed=9).load(tmp_path / "model.pt")
    np.testing.assert_array_equal(loaded.predict(raw), expected)
    clone = pickle.loads(pickle.dumps(model))
    assert clone.num_measures == 3
    np.testing.assert_array_equal(clone.predict(raw), expected)
    # The report's loader rebuilds the model from the file alone.
    from sasgen.surrogates.model import state_measures

    assert state_measures(torch.load(tmp_path / "model.pt", weights_only=True)) == 3

    # A state whose count differs from the model's (the domain's) is one clear error.
    for m in (1, 2):
        with pytest.raises(SurrogateError, match=f"checkpoint predicts 3 measure\\(s\\), this "
                                                 f"model {m}"):
            model_for(domain, cfg=model.cfg, num_measures=m).load_state_dict(state)
    # A state written before the count was recorded: the head's width says it.
    old = copy.deepcopy(state)
    del old["num_measures"]
    model_for(domain, cfg=model.cfg).load_state_dict(old)
    with pytest.raises(SurrogateError, match="checkpoint predicts 3"):
        model_for(domain, cfg=model.cfg, num_measures=2).load_state_dict(old)


# ---------------------------------------------------------------------------------- scoring


@pytest.mark.parametrize("m", [1, 3])
def test_scorer_with_extra_measures_and_any_width(m):
    """M predicted measures, then the domain's extra search measures; the Jacobian's rows in
    the same order (finite differences, float64)."""
    domain = CollabLikeDomain(9)
    model = SurrogateModel(solution_dim=9, occupancy_channels=2, objective_norm=100.0, cfg=F64,
                           device="cpu", seed=1, num_measures=m)
    randomize_batchnorm(model.occ_net, model.pred_net, seed=1)
    model.rebuild_fast()
    scorer = SurrogateScorer(model, domain)
    assert scorer.measure_dim == m + 3
    raw = np.random.default_rng(2).uniform(-0.2, 0.9, size=(5, 9))
    obj, meas, jac, finite = scorer.score_with_jacobian(raw)
    assert meas.shape == (5, m + 3) and jac.shape == (5, 1 + m + 3, 9) and finite.all()
    y = model.predict(domain.surrogate_input(raw.copy()))
    np.testing.assert_allclose(meas[:, :m], y[:, 1:], atol=1e-10)
    extra = domain.surrogate_extra_measures(torch.as_tensor(raw)).numpy()
    np.testing.assert_allclose(meas[:, m:], extra, atol=1e-12)
    np.testing.assert_allclose(np.concatenate([obj[:, None], meas], 1), full_function(scorer, raw),
                               atol=1e-10)
    fd = finite_difference_jacobian(scorer, raw, jac.shape)
    np.testing.assert_allclose(jac, fd, atol=1e-5, rtol=1e-4)
    assert np.all(jac[:, 1 : 1 + m, [0, 3, 6]] == 0)  # the net never sees the dead entries
    empty = scorer.score_with_jacobian(np.zeros((0, 9)))
    assert empty.measures.shape == (0, m + 3) and empty.jacobian.shape == (0, m + 4, 9)


# ---------------------------------------------------------------------------------- SAS / DSAS


TINY = ["algo.inner_itrs=3", "algo.initial_sols=24", "surrogate.training.epochs=10",
        "surrogate.training.standardize_targets=true", "progress=false",
        "tracking.enabled=false", "device=cpu", "eval.isolation=none", "budget=40", "seed=1"]


def _run(tmp_path, monkeypatch, cls, overrides):
    from support import compose_config

    import sasgen.viz
    from sasgen.run import run
    from sasgen.tracking import MemorySink

    # The search itself is what this test checks; the end-of-run heatmap of these archives
    # (3+ measures: the grid of max-projections) has its own, test_measure_heatmaps.py.
    monkeypatch.setattr(sasgen.viz, "save_archive_heatmap",
                        lambda archive, path, **kwargs: str(path))
    cfg = compose_config(TINY + overrides)
    with open_dict(cfg):
        cfg.domain = OmegaConf.create(domain_config(cls))
    mem = MemorySink()
    return run(cfg, output_dir=tmp_path / "run", extra_sinks=[mem]), mem


@pytest.mark.parametrize("cls, algo", [(ThreeMeasureDomain, "sas"), (ThreeMeasureDomain, "dsas"),
                                       (OneMeasureDomain, "sas")])
def test_surrogate_run_end_to_end(tmp_path, monkeypatch, cls, algo):
    result, mem = _run(tmp_path, monkeypatch, cls, [f"algo={algo}"])
    a = result.algorithm
    m = len(cls.measures)
    assert a.evals == 40 and a.model.num_outputs == 1 + m
    assert a.dataset.targets.shape == (40 - a.failed, 1 + m)
    assert a.final_archive.measure_dim == m and len(a.final_archive) > 0
    assert a.surrogate_archive.measure_dim == m
    keys = set().union(*(k.keys() for _, k in mem.metrics))
    for name in cls.measures:
        assert f"surrogate/mae_{name.name}" in keys
    assert "surrogate/cell_hit" in keys
    assert max(k.get("surrogate/picks", 0) for _, k in mem.metrics) > 0  # the surrogate led
    state = torch.load(result.output_dir / "surrogate" / "model.pt", weights_only=True)
    assert state["num_measures"] == m


def test_check_config_names_a_domain_without_measures():
    from support import compose_config

    from sasgen.algorithms.surrogate_assisted import SAS

    domain = build(ThreeMeasureDomain)
    domain.measures = ()
    cfg = compose_config(["algo=sas", "domain=teleop"])
    with pytest.raises(ConfigError, match="surrogate.*declares no measures") as info:
        SAS.check_config(cfg, domain)
    assert "\n" not in str(info.value)


def test_resume_refuses_a_surrogate_of_another_measure_count():
    from support import compose_config

    from sasgen.algorithms.surrogate_assisted import SAS

    cfg = compose_config(["algo=sas", "domain=teleop", "device=cpu"])

    def algo(cls):
        return SAS(domain=build(cls), algo_cfg=cfg.algo, surrogate_cfg=cfg.surrogate, budget=40,
                   seed=0, device="cpu")

    three, one = algo(ThreeMeasureDomain), algo(OneMeasureDomain)
    assert three.model.num_outputs == 4 and one.model.num_outputs == 2
    with pytest.raises(SurrogateError, match="predicts 3 measure\\(s\\), the domain "
                                             "'onemeasuredomain' has 1"):
        one.load_state_dict(three.state_dict())
    again = algo(ThreeMeasureDomain)
    again.load_state_dict(three.state_dict())
    assert again.model.num_measures == 3
