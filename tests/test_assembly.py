"""The assembly of a run (:mod:`sasgen.assembly`): validated once, the domain built once per
process on the way to a run, the run executing what was assembled."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf
from support import compose_config

from sasgen.assembly import Assembly, Validated, assemble, validate
from sasgen.checkpoint import config_fingerprint
from sasgen.config import ConfigError

TINY = ["algo=random", "domain=teleop", "budget=4", "algo.batch_size=2", "eval=local",
        "eval.isolation=none", "tracking.enabled=false", "progress=false", "checkpoint=false",
        "threads=1"]


@pytest.fixture
def domain_builds(monkeypatch):
    """The number of teleop domains constructed in this process from here on."""
    from sasgen.domains.teleop import TeleopDomain

    builds = []
    original = TeleopDomain.__init__

    def counting(self, *args, **kwargs):
        builds.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(TeleopDomain, "__init__", counting)
    return builds


def test_validate_returns_the_typed_config_the_domain_and_the_algorithm(domain_builds):
    cfg = compose_config(["algo=random", "domain=teleop"])
    checked = validate(cfg)
    assert isinstance(checked, Validated) and len(domain_builds) == 1
    assert checked.algorithm_class.__name__ == "RandomSearch"
    assert (OmegaConf.to_container(checked.cfg.domain)
            == OmegaConf.to_container(checked.domain.settings))
    assert OmegaConf.get_type(checked.cfg.domain).__name__ == "TeleopSettings"
    assert OmegaConf.get_type(cfg.domain) is dict  # the caller's config is left as it was
    # The typed config has the fingerprint of the config it came from.
    assert config_fingerprint(checked.cfg) == config_fingerprint(cfg)


def test_a_run_builds_its_domain_once(tmp_path, domain_builds):
    """Validation, the algorithm, the fingerprint and in-process evaluation share one domain."""
    from sasgen.run import run

    result = run(compose_config(TINY), output_dir=tmp_path / "run")
    assert result.algorithm.evals == 4
    assert len(domain_builds) == 1


def test_assemble_takes_what_validate_built(tmp_path, domain_builds):
    checked = validate(compose_config(TINY))
    assembly = assemble(checked, output_dir=tmp_path / "run")
    assert isinstance(assembly, Assembly) and len(domain_builds) == 1
    assert assembly.domain is checked.domain and assembly.algorithm.domain is checked.domain
    assert assembly.output_dir == tmp_path / "run" and assembly.run_id is None
    assert assembly.fingerprint == config_fingerprint(compose_config(TINY))
    assembly.algorithm.close()


def test_a_new_run_in_a_used_folder_is_refused_before_the_algorithm_is_built(tmp_path):
    used = tmp_path / "run"
    used.mkdir()
    (used / "metrics.jsonl").write_text("")
    with pytest.raises(ConfigError, match="hydra.run.dir: .* already holds a run"):
        assemble(compose_config(TINY), output_dir=used)


def test_run_takes_an_assembly_or_a_config_with_its_folder(tmp_path):
    from sasgen.run import run

    with pytest.raises(TypeError, match="output_dir"):
        run(compose_config(TINY))
    assembly = assemble(compose_config(TINY), output_dir=tmp_path / "run")
    with pytest.raises(TypeError, match="Assembly"):
        run(assembly, output_dir=tmp_path / "other")
    assembly.algorithm.close()
