"""Algorithms are plugins the way domains are (`docs/extending.md` §5): ``algo._target_`` names
the class, loaded by the loader the domains share; the class's own schema types its settings;
the params a run leaves out, and the reports' labels and order, come from the classes."""

from __future__ import annotations

import dataclasses

import pytest
from omegaconf import OmegaConf
from support import compose_config

from sasgen import plugins
from sasgen.algorithms.base import AlgoSettings, algorithm_dependent_keys
from sasgen.algorithms.registry import (
    BUILTIN_ALGORITHMS,
    BUILTINS,
    algorithm_class,
    algorithm_settings,
    builtin_algorithm_classes,
)
from sasgen.assembly import validate
from sasgen.checkpoint import config_fingerprint
from sasgen.config import ConfigError
from sasgen.domains import domain_class
from sasgen.report.runs import Names, RunRecord

NAMES = ("dsas", "sas", "cma_mae", "map_elites", "random")


def test_every_builtin_is_named_by_its_target_and_typed_by_its_own_schema():
    classes = builtin_algorithm_classes()
    assert [f"{c.__module__}.{c.__name__}" for c in classes] == list(BUILTIN_ALGORITHMS)
    for name, cls in zip(NAMES, classes):
        cfg = compose_config([f"algo={name}"])
        assert cfg.algo._target_ == f"{cls.__module__}.{cls.__name__}"
        assert "kind" not in cfg.algo and "extra" not in cfg.algo
        typed = algorithm_settings(cfg.algo)
        assert OmegaConf.get_type(typed) is cls.settings_schema
        assert issubclass(cls.settings_schema, AlgoSettings)
    # Each schema holds its own algorithm's settings, not every algorithm's.
    fields = {c.__name__: {f.name for f in dataclasses.fields(c.settings_schema)} for c in classes}
    assert fields["RandomSearch"] == {"_target_", "name", "num_emitters", "batch_size"}
    assert "inner_itrs" not in fields["CMAMAE"] and "ranker" in fields["CMAMAE"]
    assert {"inner_itrs", "lr", "zero_parent"} <= fields["DSAS"]


def test_domains_and_algorithms_share_one_loader(monkeypatch):
    calls = []
    real = plugins.plugin_class

    def spy(target, **kwargs):
        calls.append((target, kwargs["key"]))
        return real(target, **kwargs)

    monkeypatch.setattr("sasgen.domains.plugin_class", spy)
    monkeypatch.setattr("sasgen.algorithms.registry.plugin_class", spy)
    cfg = compose_config(["algo=sas", "domain=teleop"])
    domain_class(cfg.domain)
    algorithm_class(cfg.algo)
    assert calls == [("sasgen.domains.teleop.TeleopDomain", "domain._target_"),
                     ("sasgen.algorithms.surrogate_assisted.SAS", "algo._target_")]
    # One syntax (module.Class) and one set of messages for both.
    for key, call in (("domain._target_", lambda t: domain_class({"_target_": t})),
                      ("algo._target_", lambda t: algorithm_class({"_target_": t}))):
        with pytest.raises(ConfigError, match=f"^invalid config: {key}: cannot import "):
            call("nosuch.module.Thing")
        with pytest.raises(ConfigError, match=f"^invalid config: {key}: must name the "):
            call("nodots")
        with pytest.raises(ConfigError, match=f"^invalid config: {key}: .* is not a "):
            call("sasgen.config.Config")


def test_the_old_kind_key_is_named():
    with pytest.raises(ConfigError, match=r"^invalid config: algo\.kind: .*algo\._target_"):
        algorithm_class({"name": "walk", "kind": "my_algorithm.RandomWalk"})


def test_algorithm_dependent_keys_come_from_the_classes():
    keys = algorithm_dependent_keys(*builtin_algorithm_classes())
    assert {"algo.num_emitters", "algo.batch_size", "algo.lr", "algo.zero_parent",
            "algo.inner_itrs", "algo.pipeline", "surrogate", "domain.x0", "domain.sigma0",
            "domain.map_elites", "domain.downsample_dims"} <= set(keys)
    assert "algo.name" not in keys and "algo._target_" not in keys

    @dataclasses.dataclass
    class WalkSettings(AlgoSettings):
        step: float = 0.1

    class Walk(builtin_algorithm_classes()[-1]):
        settings_schema = WalkSettings
        config_keys = ("algo.step", "domain.corridor_width")

    assert {"algo.step", "domain.corridor_width"} <= set(algorithm_dependent_keys(Walk))


def test_params_leave_out_what_the_algorithm_does_not_read():
    from sasgen.run import _params

    random = _params(validate(compose_config(["algo=random"])).cfg)
    assert [k for k in random if k.startswith("algo.")] == ["algo._target_", "algo.name",
                                                            "algo.batch_size"]
    assert not [k for k in random if k.startswith("surrogate")]
    assert (random["facts.algo_label"], random["facts.algo_rank"]) == ("Random Search", 4)
    sas = _params(validate(compose_config(["algo=sas"])).cfg)
    assert "algo.inner_itrs" in sas and "algo.lr" not in sas and "algo.zero_parent" not in sas
    dsas = _params(validate(compose_config(["algo=dsas"])).cfg)
    assert "algo.lr" in dsas and "algo.zero_parent" in dsas


def test_the_reports_labels_and_order_are_the_classes():
    """The registry's one table of the built-ins (what a report names them by, without
    importing them) says what the classes say."""
    classes = builtin_algorithm_classes()
    assert tuple(b.name for b in BUILTINS) == NAMES
    assert [c.report_rank for c in classes] == sorted(c.report_rank for c in classes)
    assert [c.label for c in classes] == [b.label for b in BUILTINS]
    assert Names().order() == NAMES
    assert [Names().algo(n) for n in NAMES] == [c.label for c in classes]


def _record(algo: str, params: dict) -> RunRecord:
    """A run as the report reads it back: its params as MLflow holds them (strings)."""
    return RunRecord(run_id=algo, experiment_id="0", name="", algo=algo, domain="d", seed=1,
                     params={k: str(v) for k, v in params.items()}, metrics={}, tags={})


def test_an_outside_algorithm_is_labelled_and_ordered_by_its_class():
    """A run logs its class's label and rank (``algorithm_facts``); the report's names come
    from its own runs, and nothing of them is left for the next report."""
    from sasgen.report import runs
    from sasgen.run import algorithm_facts

    base = builtin_algorithm_classes()[-1]
    walk = type("Walk", (base,), {"label": "Random walk", "report_rank": 5})
    hill = type("Hill", (base,), {"label": "Hill climb", "report_rank": 4.5})
    impostor = type("Impostor", (base,), {"label": "not this", "report_rank": 9})
    records = [_record("walk", algorithm_facts(walk)), _record("hill", algorithm_facts(hill)),
               _record("sas", algorithm_facts(impostor)), _record("zeta", {})]
    names = Names.of(records)
    assert names.algo("walk") == "Random walk" and names.label("hill (budget=40)") == (
        "Hill climb (budget=40)")
    assert names.algo("sas") == "SAS" and names.algo("zeta") == "zeta"
    assert names.order() == (*NAMES, "hill", "walk")
    assert runs._order({"zeta", "walk", "dsas", "hill"}, names.order(), ()) == [
        "dsas", "hill", "walk", "zeta"]
    assert [g.algo for g in runs.group_runs(records)] == ["sas", "hill", "walk", "zeta"]
    # the names belong to those runs: another report's (or none) knows nothing of them
    assert Names.of([_record("walk", {})]).algo("walk") == "walk"
    assert runs.BUILTIN_NAMES.algo("walk") == "walk" and runs.BUILTIN_NAMES.order() == NAMES
    with pytest.raises(TypeError):
        names.algo_labels["walk"] = "changed"  # read-only


def test_the_fingerprint_types_the_algo_node():
    raw = compose_config(["algo=dsas", "domain=teleop"])
    assert config_fingerprint(validate(raw).cfg) == config_fingerprint(raw)
    spelled = compose_config(["algo=dsas", "domain=teleop", "algo.inner_itrs=10000"])
    assert config_fingerprint(spelled) == config_fingerprint(raw)  # a default spelled out
    other = compose_config(["algo=dsas", "domain=teleop", "algo.inner_itrs=10"])
    assert config_fingerprint(other) != config_fingerprint(raw)
