"""SurrogateDataset (`docs/surrogate.md` §4)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from surrogate_helpers import random_grids

from sasgen.surrogates import SurrogateDataset


@dataclasses.dataclass
class FakeResult:
    ok: bool
    search_objective: float = 0.0
    measures: np.ndarray | None = None
    occupancy: np.ndarray | None = None


class ZeroDeadDomain:
    objective_norm = 100.0

    def surrogate_input(self, s):
        s[:, [0, 3, 6]] = 0
        return s


def test_keeps_each_scenarios_own_grids():
    rng = np.random.default_rng(0)
    ds = SurrogateDataset(solution_dim=9, occupancy_channels=2)
    g1, g2 = random_grids(rng, 3, 2), random_grids(rng, 4, 2)
    ds.add(rng.random((3, 9)), g1, rng.random((3, 3)))
    ds.add(rng.random((4, 9)), g2, rng.random((4, 3)))
    assert len(ds) == 7
    assert ds.inputs.shape == (7, 9) and ds.grids.shape == (7, 2, 32, 32)
    assert ds.targets.shape == (7, 3)
    np.testing.assert_allclose(ds.grids[:3], g1, rtol=1e-6)
    np.testing.assert_allclose(ds.grids[3:], g2, rtol=1e-6)
    assert not np.allclose(ds.grids[3], ds.grids[4])
    assert ds.inputs.dtype == np.float32


def test_metadata_bug_flag():
    rng = np.random.default_rng(1)
    ds = SurrogateDataset(solution_dim=9, occupancy_channels=1, reproduce_metadata_bug=True)
    g1, g2 = random_grids(rng, 3, 1), random_grids(rng, 2, 1)
    ds.add(rng.random((3, 9)), g1, rng.random((3, 3)))
    ds.add(rng.random((2, 9)), g2, rng.random((2, 3)))
    for i in range(3):
        np.testing.assert_allclose(ds.grids[i], g1[0], rtol=1e-6)
    for i in range(3, 5):
        np.testing.assert_allclose(ds.grids[i], g2[0], rtol=1e-6)


def test_single_channel_grids_without_channel_axis():
    rng = np.random.default_rng(2)
    ds = SurrogateDataset(solution_dim=9, occupancy_channels=1)
    ds.add(rng.random((2, 9)), random_grids(rng, 2, 1)[:, 0], rng.random((2, 3)))
    assert ds.grids.shape == (2, 1, 32, 32)


def test_rejects_bad_shapes_and_nonfinite():
    rng = np.random.default_rng(3)
    ds = SurrogateDataset(solution_dim=9, occupancy_channels=2)
    with pytest.raises(ValueError):
        ds.add(rng.random((2, 9)), random_grids(rng, 2, 1), rng.random((2, 3)))
    with pytest.raises(ValueError):
        ds.add(rng.random((2, 9)), random_grids(rng, 2, 2), rng.random((2, 2)))
    y = rng.random((2, 3))
    y[1, 0] = np.nan
    with pytest.raises(ValueError):
        ds.add(rng.random((2, 9)), random_grids(rng, 2, 2), y)
    assert len(ds) == 0


def test_add_results_uses_surrogate_input_and_skips_failures():
    rng = np.random.default_rng(4)
    raw = rng.random((3, 9)) + 1.0
    grids = random_grids(rng, 3, 2)
    results = [
        FakeResult(True, 50.0, np.array([0.1, 0.2]), grids[0]),
        FakeResult(False),
        FakeResult(True, 20.0, np.array([0.3, 0.4]), grids[2]),
    ]
    ds = SurrogateDataset(solution_dim=9, occupancy_channels=2)
    assert ds.add_results(ZeroDeadDomain(), raw, results) == 2
    assert np.all(ds.inputs[:, [0, 3, 6]] == 0)
    np.testing.assert_allclose(ds.inputs[:, 1], raw[[0, 2], 1], rtol=1e-6)
    np.testing.assert_allclose(ds.targets, [[0.5, 0.1, 0.2], [0.2, 0.3, 0.4]], rtol=1e-6)
    np.testing.assert_allclose(ds.grids[1], grids[2], rtol=1e-6)
    assert raw[0, 0] > 1.0  # the caller's array is untouched


def test_state_dict_and_npz_round_trip(tmp_path):
    rng = np.random.default_rng(5)
    ds = SurrogateDataset(solution_dim=11, occupancy_channels=2)
    ds.add(rng.random((5, 11)), random_grids(rng, 5, 2), rng.random((5, 3)))
    path = tmp_path / "dataset.npz"
    ds.save(path)
    back = SurrogateDataset.load(path)
    assert len(back) == 5 and back.solution_dim == 11 and back.occupancy_channels == 2
    for a, b in ((ds.inputs, back.inputs), (ds.grids, back.grids), (ds.targets, back.targets)):
        np.testing.assert_array_equal(a, b)
    other = SurrogateDataset(solution_dim=11, occupancy_channels=2)
    other.load_state_dict(ds.state_dict())
    np.testing.assert_array_equal(other.grids, ds.grids)
    with np.load(path, allow_pickle=False) as z:  # plain arrays only
        assert set(z.files) >= {"inputs", "grids", "targets"}
    with pytest.raises(ValueError):
        SurrogateDataset(solution_dim=9, occupancy_channels=2).load_state_dict(ds.state_dict())
