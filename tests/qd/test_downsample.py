"""Downsampling draws exactly one elite per occupied block (docs/algorithms.md §4.4)."""

from __future__ import annotations

import numpy as np

from sasgen.domains.base import ArchiveSpec
from sasgen.qd.archives import make_archive
from sasgen.qd.downsample import downsample_elites


def _filled_archive(n=400, seed=0):
    spec = ArchiveSpec(dims=(10, 20), ranges=((0.0, 1.0), (0.0, 1.0)))
    archive = make_archive(spec, solution_dim=3, seed=seed)
    rng = np.random.default_rng(seed)
    meas = rng.uniform(0, 1, size=(n, 2)) ** 2  # uneven: some blocks empty
    archive.add(rng.normal(size=(n, 3)), rng.uniform(0, 10, n), meas)
    return archive


def test_one_elite_per_occupied_block():
    archive = _filled_archive()
    picks = downsample_elites(archive, (5, 4), np.random.default_rng(1))
    data = archive.data(["measures", "index"])
    grid = np.asarray(archive.int_to_grid_index(data["index"]))
    blocks = {tuple(b) for b in grid // np.array([2, 5])}
    assert len(picks["solution"]) == len(blocks)
    # every pick lies in a distinct block, and each pick is a real elite of its block
    pgrid = np.asarray(archive.int_to_grid_index(archive.index_of(picks["measures"])))
    pblocks = [tuple(b) for b in pgrid // np.array([2, 5])]
    assert len(set(pblocks)) == len(pblocks) and set(pblocks) == blocks
    assert np.all(np.diff(picks["block"]) > 0)
    for sol, obj in zip(picks["solution"], picks["objective"]):
        match = np.all(np.isclose(archive.data("solution"), sol), axis=1)
        assert match.sum() == 1
        assert np.isclose(archive.data("objective")[match][0], obj)


def test_draw_is_uniform_within_a_block():
    spec = ArchiveSpec(dims=(4,), ranges=((0.0, 1.0),))
    archive = make_archive(spec, solution_dim=1, seed=0)
    archive.add(np.arange(4.0)[:, None], np.ones(4), np.array([[0.1], [0.3], [0.6], [0.9]]))
    rng = np.random.default_rng(0)
    counts = np.zeros(4)
    for _ in range(2000):
        pick = downsample_elites(archive, (1,), rng)
        assert len(pick["solution"]) == 1
        counts[int(pick["solution"][0, 0])] += 1
    assert np.all(np.abs(counts / 2000 - 0.25) < 0.04)


def test_empty_archive_gives_no_picks():
    spec = ArchiveSpec(dims=(4, 4), ranges=((0.0, 1.0), (0.0, 1.0)))
    archive = make_archive(spec, solution_dim=2, seed=0)
    picks = downsample_elites(archive, (2, 2), np.random.default_rng(0))
    assert picks["solution"].shape == (0, 2)


def test_same_seed_same_picks():
    a = downsample_elites(_filled_archive(), (5, 4), np.random.default_rng(7))
    b = downsample_elites(_filled_archive(), (5, 4), np.random.default_rng(7))
    np.testing.assert_array_equal(a["solution"], b["solution"])


def _rows(solutions):
    return {tuple(np.round(s, 12)) for s in solutions}


def test_evaluation_batch_keeps_the_paper_rule_cuts_and_tops_up_by_predicted_objective():
    from sasgen.qd.downsample import evaluation_batch

    archive = _filled_archive()
    picks = downsample_elites(archive, (5, 4), np.random.default_rng(1))
    k = len(picks["solution"])
    assert 5 < k < archive.stats.num_elites
    # None: the paper's rule, every pick in block order (the same array).
    assert evaluation_batch(picks, archive, None) is picks["solution"]
    # Fewer: the picks with the highest predicted objective.
    few = evaluation_batch(picks, archive, 5)
    best = np.argsort(-picks["objective"], kind="stable")[:5]
    np.testing.assert_array_equal(few, picks["solution"][best])
    # More: every pick, then the other elites by predicted objective, never one twice.
    n = k + 7
    many = evaluation_batch(picks, archive, n)
    assert len(many) == n and len(_rows(many)) == n
    assert _rows(many[:k]) == _rows(picks["solution"])
    data = archive.data(["solution", "objective"])
    others = ~np.isin(np.arange(len(data["objective"])), [
        int(np.flatnonzero(np.all(np.isclose(data["solution"], s), axis=1))[0])
        for s in picks["solution"]])
    top = np.argsort(-data["objective"][others], kind="stable")[:7]
    assert _rows(many[k:]) == _rows(data["solution"][others][top])
    # Past the archive's elites: all of them, once each.
    everything = evaluation_batch(picks, archive, 10_000)
    assert len(everything) == archive.stats.num_elites == len(_rows(everything))
