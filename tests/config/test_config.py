"""Every algo x domain composes; bad overrides fail at composition or validation, key named."""

from __future__ import annotations

import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf import OmegaConf
from support import compose_config

from sasgen.assembly import validate
from sasgen.config import ConfigError
from sasgen.domains import build_domain

ALGOS = ["random", "map_elites", "cma_mae", "sas", "dsas"]
DOMAINS = ["teleop", "teleop_blend", "collab1", "collab2", "collab1_human"]


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("domain", DOMAINS)
def test_every_algo_domain_composes_and_validates(algo, domain):
    cfg = compose_config([f"algo={algo}", f"domain={domain}"])
    checked = validate(cfg)
    assert checked.algorithm_class.__module__ + "." + checked.algorithm_class.__name__ == \
        cfg.algo._target_
    assert cfg.algo.name == algo and checked.cfg.algo.name == algo
    assert cfg.domain.name == domain
    d, dom = cfg.domain, build_domain(cfg.domain)
    assert len(d.x0) == dom.solution_dim == len(dom.theta)
    assert len(d.search_archive.dims) == len(d.downsample_dims) == len(dom.search_measure_names)
    assert list(d.search_archive.dims[:2]) == list(d.final_archive.dims)
    assert dom.measure_names == dom.search_measure_names[:2]
    assert dom.objective.range == (0.0, dom.objective.max_time)


def test_paper_settings():
    """Spot-check the paper's hyperparameters (docs/algorithms.md §2–§3)."""
    cfg = validate(compose_config(["algo=cma_mae", "domain=teleop"])).cfg  # schemas' defaults
    assert cfg.budget == 10_000
    assert (cfg.algo.num_emitters, cfg.algo.batch_size) == (8, 37)
    assert (cfg.algo.ranker, cfg.algo.selection_rule, cfg.algo.restart_rule) == ("imp", "mu", "basic")
    assert cfg.domain.sigma0 == 0.01
    assert cfg.domain.search_archive.learning_rate == 0.1
    assert cfg.domain.search_archive.threshold_min == 0.0
    assert build_domain(cfg.domain).final_archive.learning_rate is None
    dsas = validate(compose_config(["algo=dsas", "domain=collab1"])).cfg
    assert dsas.algo.selection_rule == "filter" and dsas.algo.lr == 1.0
    assert dsas.algo.grad_opt == "gradient_ascent" and dsas.algo.inner_itrs == 10_000
    assert dsas.domain.sigma0 == 1.0 and list(dsas.domain.x0) == [0.0] * 9
    assert list(dsas.domain.search_archive.dims) == [27, 65, 2, 2, 2]
    assert compose_config(["domain=teleop_blend"]).domain.max_time == 20.0
    human = compose_config(["domain=collab1_human"]).domain
    assert build_domain(human).solution_dim == 11 and human.human_search


@pytest.mark.parametrize(
    "override",
    ["seed=abc", "budget=1.5", "sed=1", "device=[1]", "domain.nokey=1"],
)
def test_bad_override_fails_at_composition(override):
    with pytest.raises(ConfigCompositionException):
        compose_config([override])


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["domain.sigma0=big"], "domain.sigma0"),
        (["domain=collab1", "domain.measures=foo"], "domain.measures"),
        (["domain=collab1", "domain.collision_schedule=sometimes"], "domain.collision_schedule"),
        (["domain=collab1_human", "domain.human_penalty=triple"], "domain.human_penalty"),
        (["domain.user_command=z"], "domain.user_command"),
        (["domain.max_time=abc"], "domain.max_time"),
        (["+domain.nokey=1"], "domain.nokey"),
        (["domain._target_=nosuch.Domain"], "domain._target_"),
        (["domain._target_=sasgen.config.Config"], "domain._target_"),
    ],
)
def test_domain_settings_are_typed_by_the_domains_schema(overrides, key):
    """The domain node is typed by its own class's schema when the config is validated, before
    any work: a bad type, enum value or key names ``domain.<key>``."""
    with pytest.raises(ConfigError, match=f"invalid config: {key}:"):
        validate(compose_config(overrides))


def test_unknown_group_option_fails():
    with pytest.raises(MissingConfigException, match="algo/foo"):
        compose_config(["algo=foo"])
    with pytest.raises(MissingConfigException, match="domain/moon"):
        compose_config(["domain=moon"])


@pytest.mark.parametrize(
    "override, key",
    [
        ("budget=-5", "budget"),
        ("budget=0", "budget"),
        ("algo.batch_size=0", "algo.batch_size"),
        ("domain.final_archive.dims=[25]", "domain.final_archive.ranges"),
        ("domain.downsample_dims=[50,20]", "domain.downsample_dims[0]"),
        ("domain.search_archive.learning_rate=null", "domain.search_archive.learning_rate"),
        ("domain.x0=[0.6]", "domain.x0"),
        ("surrogate.training.batch_size=1", "surrogate.training.batch_size"),
        ("surrogate.training.lr=0", "surrogate.training.lr"),
    ],
)
def test_validation_names_the_key(override, key):
    cfg = compose_config([override])
    with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
        validate(cfg)


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["device=tpu"], "device"),
        (["eval.kind=ray"], "eval.kind"),
        (["eval.isolation=thread"], "eval.isolation"),
        (["surrogate.model=gp"], "surrogate.model"),
        (["surrogate.architecture.predictor.fusion=middle"], "surrogate.architecture.predictor.fusion"),
        (["surrogate.inference.dtype=bf16"], "surrogate.inference.dtype"),
        (["surrogate.inference.jacobian_dtype=bfloat16"], "surrogate.inference.jacobian_dtype"),
        (["surrogate.training.optimizer=sgd"], "surrogate.training.optimizer"),
        (["surrogate.training.epoch=3"], "surrogate.training.epoch"),
    ],
)
def test_bad_choices_fail_at_composition_naming_the_key(overrides, key):
    with pytest.raises(ConfigCompositionException) as info:
        compose_config(overrides)
    text = f"{info.value} {info.value.__cause__}"
    assert key in text


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["algo.selection_rule=best"], "algo.selection_rule"),
        (["algo.restart_rule=never"], "algo.restart_rule"),
        (["algo=cma_mae", "algo.ranker=best"], "algo.ranker"),
        (["algo=dsas", "algo.zero_parent=maybe"], "algo.zero_parent"),
        (["algo=dsas", "algo.grad_opt=sgd"], "algo.grad_opt"),
        (["algo=dsas", "algo.inner_itrs=many"], "algo.inner_itrs"),
        (["algo=sas", "algo.inner_iters=20"], "algo.inner_iters"),  # a typo of inner_itrs
        (["algo=random", "algo.inner_itrs=20"], "algo.inner_itrs"),  # not random search's
        (["algo._target_=nosuch.Algo"], "algo._target_"),
        (["algo._target_=sasgen.config.Config"], "algo._target_"),
    ],
)
def test_algorithm_settings_are_typed_by_the_algorithms_schema(overrides, key):
    """The algo node is typed by its own class's schema when the config is validated, before
    any work (as a domain's): a bad type, enum value or key names ``algo.<key>``. At
    composition any key may be set without ``+``."""
    cfg = compose_config(overrides)
    with pytest.raises(ConfigError, match=f"invalid config: {key}:"):
        validate(cfg)


def test_surrogate_defaults_live_once():
    """Training / inference defaults are the schema's, the architecture is the YAML's."""
    from sasgen.config import SURROGATE_CONF_DIR, SurrogateConfig, surrogate_settings

    for path in SURROGATE_CONF_DIR.glob("*.yaml"):
        raw = OmegaConf.load(path)
        assert "training" not in raw, f"{path.name} repeats the schema's training defaults"
        assert set(raw.get("inference", {})) <= {"channels_last"}, path.name
    schema = OmegaConf.structured(SurrogateConfig)
    assert all(schema.architecture[k] is None for k in ("occupancy", "predictor", "mlp"))
    composed = OmegaConf.to_container(compose_config(["surrogate=occupancy"]).surrogate,
                                      resolve=True, enum_to_str=True)
    assert surrogate_settings(composed) == composed == surrogate_settings(None)
    assert surrogate_settings({"model": "mlp"})["architecture"]["mlp"]["hidden"] == [
        128, 256, 256, 256, 128]


def test_eval_tracking_and_report_defaults_live_once():
    """The schemas hold these defaults; the YAML files only choose (eval.kind) or override."""
    import inspect
    from pathlib import Path

    from sasgen.config import EvalConfig
    from sasgen.eval.dask import DaskEvaluator

    conf = Path(__file__).resolve().parents[2] / "sasgen" / "conf"
    for name in ("local", "dask"):
        assert set(OmegaConf.load(conf / "eval" / f"{name}.yaml")) == {"kind"}
    assert "tracking" not in OmegaConf.load(conf / "config.yaml")
    # conf/report.yaml holds site settings only: none repeats its schema's default (the
    # paper's domain order is a setting, the schema's default is no preferred order).
    from sasgen.inspect.config import ExploreConfig, ReplayConfig
    from sasgen.report.config import ReportConfig, SurrogateTableConfig

    schemas = {"report": ReportConfig, "surrogate_table": SurrogateTableConfig,
               "replay": ReplayConfig, "explore": ExploreConfig}
    site = OmegaConf.load(conf / "report.yaml")
    assert set(site) == set(schemas)
    for section, schema in schemas.items():
        default = OmegaConf.structured(schema)
        for key, value in site[section].items():
            assert OmegaConf.to_container(default)[key] != value, f"{section}.{key}"
    from sasgen.eval.local import LocalEvaluator

    local = inspect.signature(LocalEvaluator).parameters
    for key in ("chunk_size", "timeout_s", "isolation"):
        assert local[key].default == getattr(EvalConfig, key), key
    params = inspect.signature(DaskEvaluator).parameters
    for key in ("chunk_size", "timeout_s", "dashboard", "host"):
        assert params[key].default == getattr(EvalConfig, key), key
    assert compose_config(["eval=dask"]).eval.chunk_size == EvalConfig.chunk_size == 16


def test_config_roundtrips_to_yaml():
    cfg = compose_config(["algo=dsas", "domain=collab2"])
    text = OmegaConf.to_yaml(cfg, resolve=True)
    assert "path_overlap" in text and "dsas" in text


def test_bfloat16_on_a_cpu_without_it_fails_before_work(monkeypatch):
    """An explicit bfloat16 request on a CPU without bf16 convolutions names the key; auto
    falls back to float32 there."""
    import torch

    from sasgen.assembly import validate
    from sasgen.config import ConfigError
    from sasgen.surrogates import device as D
    from sasgen.surrogates import model as M

    monkeypatch.setattr(D, "bf16_conv_supported", lambda device="cpu": False)
    monkeypatch.setattr(M, "bf16_conv_supported", lambda device="cpu": False)
    cfg = compose_config(["algo=sas", "device=cpu", "surrogate.inference.dtype=bfloat16"])
    with pytest.raises(ConfigError, match="surrogate.inference.dtype"):
        validate(cfg)
    validate(compose_config(["algo=sas", "device=cpu", "surrogate.inference.dtype=auto"]))
    assert M._conv_dtype("auto", torch.device("cpu")) == torch.float32
    with pytest.raises(M.SurrogateError, match="bfloat16"):
        M._conv_dtype("bfloat16", torch.device("cpu"))


def test_dsas_defaults_to_the_papers_zero_parent_behaviour():
    """algo.zero_parent defaults to keep (pyribs and the paper's runs); skip is an option."""
    assert validate(compose_config(["algo=dsas"])).cfg.algo.zero_parent == "keep"
    assert compose_config(["algo=dsas", "algo.zero_parent=skip"]).algo.zero_parent == "skip"


@pytest.mark.parametrize("algo", ["sas", "dsas"])
def test_the_fast_preset_composes_with_its_levers_and_validates(algo):
    """experiment=fast (README, "Fast preset"): the CPU preset's settings plus the four
    levers, each at its measured value, and a config the run accepts."""
    from support import compose_config

    from sasgen.assembly import validate

    cfg = compose_config(["experiment=fast", f"algo={algo}", "domain=teleop"])
    validate(cfg)
    t = cfg.surrogate.training
    assert (t.steps, t.occ_steps, t.new_share, t.standardize_targets) == (80, 40, 0.5, True)
    assert (cfg.algo.inner_itrs, cfg.algo.inner_patience, str(cfg.algo.pipeline)) == (
        500, 10, "process")
    assert str(cfg.surrogate.inference.dtype) == "float32"
    assert cfg.tracking.experiment == compose_config([]).tracking.experiment
