"""The inner loop's patience rule (sasgen/qd/patience.py)."""

from __future__ import annotations

import numpy as np
import pytest
from ribs.archives import GridArchive

from sasgen.qd.patience import BlockPatience


def _archive():
    # 4 x 4 cells, downsample 2 x 2: cells (0..1, 0..1) are block 0, (2..3, 2..3) block 3
    return GridArchive(solution_dim=1, dims=[4, 4], ranges=[(0, 4), (0, 4)])


def _add(archive, cell, objective):
    archive.add(np.zeros((1, 1)), [objective], [[cell[0] + 0.5, cell[1] + 0.5]])


def test_stops_after_patience_iterations_without_a_change():
    archive = _archive()
    watch = BlockPatience(archive=archive, downsample_dims=[2, 2], patience=2, tol=0.1)
    assert not watch.update() and watch.still == 1  # an empty archive does not change
    _add(archive, (0, 0), 1.0)
    assert not watch.update() and watch.still == 0  # block 0 newly occupied
    _add(archive, (1, 1), 1.05)  # same block, rise 0.05 <= tol: no change
    assert not watch.update() and watch.still == 1
    _add(archive, (3, 3), 0.2)  # block 3 newly occupied
    assert not watch.update() and watch.still == 0
    _add(archive, (1, 0), 1.3)  # block 0's best rises 0.25 > tol
    assert not watch.update() and watch.still == 0
    assert not watch.update()
    assert watch.update()  # 2 iterations in a row without a change
    np.testing.assert_allclose(watch.block_bests(), [1.3, -np.inf, -np.inf, 0.2])


@pytest.mark.parametrize("kwargs", [{"patience": 0, "tol": 0.0}, {"patience": 3, "tol": -1.0}])
def test_bad_settings(kwargs):
    with pytest.raises(ValueError):
        BlockPatience(archive=_archive(), downsample_dims=[2, 2], **kwargs)
