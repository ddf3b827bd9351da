"""Archive construction and metrics (docs/algorithms.md §6.1, §8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sasgen.domains.base import ArchiveSpec
from sasgen.qd.archives import archive_metrics, make_archive
from sasgen.qd.emitters import CountingGradientArborescenceEmitter, UniformRandomEmitter


def test_metrics_by_hand():
    spec = ArchiveSpec(dims=(2, 2), ranges=((0.0, 1.0), (0.0, 1.0)))
    archive = make_archive(spec, solution_dim=1, seed=0)
    m = archive_metrics(archive, prefix="archive", objective_range=(0.0, 10.0))
    assert m["archive/qd_score"] == 0 and math.isnan(m["archive/obj_max"])
    archive.add(np.zeros((3, 1)), np.array([2.0, 4.0, 9.0]),
                np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9]]))
    m = archive_metrics(archive, prefix="archive", objective_range=(0.0, 10.0))
    assert m["archive/qd_score"] == pytest.approx(15.0)  # offset 0: sum of objectives
    assert m["archive/coverage"] == pytest.approx(0.75)
    assert m["archive/num_elites"] == 3
    assert m["archive/obj_max"] == 9.0 and m["archive/obj_mean"] == pytest.approx(5.0)
    assert m["archive/qd_score_per_cell_range"] == pytest.approx(15.0 / (4 * 10.0))


def test_soft_archive_rejects_below_threshold_min():
    spec = ArchiveSpec(dims=(2,), ranges=((0.0, 1.0),), learning_rate=0.1, threshold_min=0.0)
    archive = make_archive(spec, solution_dim=1, seed=0)
    info = archive.add(np.zeros((2, 1)), np.array([-1000.0, 3.0]), np.array([[0.1], [0.9]]))
    assert list(info["status"]) == [0, 2]
    assert archive.stats.num_elites == 1


def test_uniform_emitter_uses_sampler_and_pickles_without_it():
    import pickle

    spec = ArchiveSpec(dims=(2,), ranges=((0.0, 1.0),), learning_rate=0.1, threshold_min=0.0)
    archive = make_archive(spec, solution_dim=2, seed=0)
    em = UniformRandomEmitter(archive, sampler=lambda rng, n: rng.uniform(0.5, 0.6, (n, 2)),
                              batch_size=5, seed=3)
    sols = em.ask()
    assert sols.shape == (5, 2) and np.all((sols >= 0.5) & (sols <= 0.6))
    clone = pickle.loads(pickle.dumps(em))
    assert clone._sampler is None


def test_zero_parent_quirk_is_counted_and_skip_keeps_theta():
    """With 'filter' selection and lr=1, an iteration with no new solution sends theta to 0."""
    spec = ArchiveSpec(dims=(4,), ranges=((0.0, 1.0),), learning_rate=0.1, threshold_min=0.0)
    for mode, expect_origin in (("keep", True), ("skip", False)):
        archive = make_archive(spec, solution_dim=2, seed=0)
        archive.add(np.array([[9.0, 9.0]]), np.array([1.0]), np.array([[0.9]]))
        em = CountingGradientArborescenceEmitter(
            archive, zero_parent=mode, x0=np.array([5.0, 5.0]), sigma0=0.1, lr=1.0,
            ranker="imp", selection_rule="filter", restart_rule="basic",
            grad_opt="gradient_ascent", normalize_grad=True, bounds=None, batch_size=4, seed=1)
        sol = em.ask_dqd()
        # Objective below threshold_min: nothing is ever added.
        jac = np.ones((1, 2, 2))
        add = archive.add(sol, np.array([-5.0]), np.array([[0.5]]))
        em.tell_dqd(sol, np.array([-5.0]), np.array([[0.5]]), jac, add)
        cands = em.ask()
        objs = np.array([-5.0, -6.0, -7.0, -8.0])  # distinct: no "flat ranking" restart
        add = archive.add(cands, objs, np.full((4, 1), 0.5))
        em.tell(cands, objs, np.full((4, 1), 0.5), add)
        assert em.zero_parent_events == 1
        theta = em.theta if hasattr(em, "theta") else em._grad_opt.theta
        assert np.allclose(theta, 0.0) == expect_origin
