"""Per-entry scales of θ (``domain.theta_scale``, sasgen/domains/scale.py): the map between θ
and the CMA-ES search coordinates, and the settings that choose it (docs/extending.md §3)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scaled_domain import domain_config
from support import compose_config, domain_values

from sasgen.config import ConfigError
from sasgen.domains import build_domain
from sasgen.domains.scale import ThetaScale

#: The paper's domains (``sasgen/conf/domain``): their searches are the paper's.
PAPER_DOMAINS = ("teleop", "teleop_blend", "collab1", "collab1_human", "collab2")


def test_without_a_scale_every_map_is_the_identity():
    scale = ThetaScale.identity()
    theta = np.array([[0.3, -2.0, 7.5]])
    jac = np.ones((1, 3, 3))
    assert scale.is_identity
    assert scale.to_theta(theta) is theta and scale.to_search(theta) is theta
    assert scale.jacobian(jac) is jac
    frame = pd.DataFrame({"solution_0": [1.0]})
    assert scale.frame_to_theta(frame) is frame
    assert ThetaScale.from_rule("none", np.zeros(3), np.ones(3)).is_identity


def test_round_trip_is_within_one_ulp():
    rng = np.random.default_rng(0)
    scale = ThetaScale(rng.uniform(1e-3, 1e3, size=7))
    theta = rng.normal(size=(20_000, 7)) * np.exp(rng.uniform(-8, 8, size=(20_000, 7)))
    x = scale.to_search(theta)
    np.testing.assert_allclose(x, theta / scale.scale, rtol=0)
    np.testing.assert_array_almost_equal_nulp(scale.to_theta(x), theta, nulp=1)


def test_range_rule_scales_each_entry_by_its_nominal_range():
    lower, upper = np.array([0.0, -1.0, 2.0, 0.3]), np.array([60.0, 1.0, 2.0, 1.5])
    scale = ThetaScale.from_rule("range", lower, upper)
    # A fixed (or unused) entry of range 0 stays in its own units.
    np.testing.assert_array_equal(scale.scale, [60.0, 2.0, 1.0, 1.5 - 0.3])
    x = scale.to_search(np.array([30.0, 0.0, 2.0, 0.9]))
    np.testing.assert_allclose(x, [0.5, 0.0, 2.0, 0.75])
    with pytest.raises(ValueError, match="finite bounds"):
        ThetaScale.from_rule("range", lower, np.array([np.inf, 1.0, 2.0, 1.5]))
    with pytest.raises(ValueError, match="finite bounds"):
        ThetaScale.from_rule("range", upper, lower)
    with pytest.raises(ValueError, match="> 0"):
        ThetaScale([1.0, 0.0])


def test_jacobian_is_the_chain_rule():
    """d f(θ(x)) / dx, by finite differences in x, equals jacobian(d f / dθ)."""
    scale = ThetaScale([60.0, 1.0, 5.0])
    w = np.array([[0.2, -3.0, 1.5], [1.0, 0.5, -0.1]])  # two outputs, linear in θ

    def f(x):
        return w @ scale.to_theta(x)

    x, h = np.array([0.4, 0.2, 0.7]), 1e-6
    fd = np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(scale.jacobian(w[None])[0], fd, rtol=1e-7)


def test_frame_to_theta_maps_the_solution_columns_only():
    scale = ThetaScale([60.0, 2.0])
    frame = pd.DataFrame({"solution_0": [0.5], "solution_1": [0.25], "objective": [1.0]})
    out = scale.frame_to_theta(frame)
    assert out["solution_0"].tolist() == [30.0] and out["solution_1"].tolist() == [0.5]
    assert out["objective"].tolist() == [1.0] and frame["solution_0"].tolist() == [0.5]


def test_the_domain_setting_and_its_derived_sigma0():
    plain = build_domain(domain_config())
    assert plain.theta_scale.is_identity and plain.settings.theta_scale == "none"
    # Derived sigma0: 0.1 of the narrowest range in the search coordinates.
    assert plain.sigma0 == pytest.approx(0.1 * 1.0)
    scaled = build_domain(domain_config(theta_scale="range"))
    np.testing.assert_array_equal(scaled.theta_scale.scale, [60.0, 1.0, 5.0])
    assert scaled.sigma0 == 0.1 and "sigma0" in scaled.derived_settings
    assert build_domain(domain_config(theta_scale="range", sigma0=0.3)).sigma0 == 0.3
    with pytest.raises(ConfigError, match=r"domain\.theta_scale: .*none, range"):
        build_domain(domain_config(theta_scale="per_entry"))


def test_the_paper_domains_search_theta_itself():
    for name in PAPER_DOMAINS:
        assert domain_values(name).get("theta_scale", "none") == "none", name
    assert build_domain(compose_config(["domain=teleop"]).domain).theta_scale.is_identity


def test_bounds_that_range_cannot_scale_are_a_config_error(monkeypatch):
    import scaled_domain

    monkeypatch.setattr(scaled_domain, "BOUNDS", (("distance", 0.0, np.inf, "m"),
                                                  ("share", 0.0, 1.0, ""),
                                                  ("delay", 0.0, 5.0, "s")))
    with pytest.raises(ConfigError, match=r"^invalid config: domain\.theta_scale: range needs "
                                          r"finite bounds"):
        build_domain(domain_config(theta_scale="range"))
