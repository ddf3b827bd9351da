"""When an inner loop stops paying: the patience rule of ``algo.inner_patience`` (README, "Fast
preset"; `docs/deviations.md` §13).

What an outer iteration takes from its inner loop is the downsample of the surrogate archive
(`docs/algorithms.md` §4.4): one elite per occupied block. :class:`BlockPatience` watches the
two things that decide it, the set of occupied downsample blocks and each block's best
predicted objective. An inner iteration *changes* them when a block is occupied for the first
time or a block's best prediction rises by more than ``tol`` (in the objective's own unit, e.g.
a share of ``objective_norm``). After ``patience`` inner iterations in a row without a change
the inner loop stops. The rule reads the archive only, so it makes no random draw and the run
stays deterministic.
"""

from __future__ import annotations

import numpy as np

from sasgen.qd.downsample import block_index

__all__ = ["BlockPatience"]


class BlockPatience:
    """Counts inner iterations since the downsample blocks last changed.

    Args:
        archive: The surrogate archive (a pyribs GridArchive).
        downsample_dims: The downsample grid (``domain.downsample_dims``).
        patience: Inner iterations without a change before :meth:`update` says stop (>= 1).
        tol: A block's best prediction must rise by more than this to count as a change (>= 0).
    """

    def __init__(self, *, archive, downsample_dims, patience: int, tol: float) -> None:
        if patience < 1:
            raise ValueError(f"patience must be >= 1, got {patience}")
        if not tol >= 0:
            raise ValueError(f"tol must be >= 0, got {tol}")
        self.archive = archive
        self.downsample_dims = tuple(int(d) for d in downsample_dims)
        self.patience = int(patience)
        self.tol = float(tol)
        self.best = np.full(int(np.prod(self.downsample_dims)), -np.inf)
        self.still = 0  # inner iterations in a row without a change
        # The block of every archive cell, once: update() runs after every inner iteration.
        self._cell_block = block_index(archive, np.arange(int(np.prod(archive.dims))),
                                       self.downsample_dims)

    def block_bests(self) -> np.ndarray:
        """Best predicted objective of every downsample block (-inf where empty)."""
        data = self.archive.data(["objective", "index"])
        best = np.full_like(self.best, -np.inf)
        if len(data["index"]):
            np.maximum.at(best, self._cell_block[data["index"]],
                          np.asarray(data["objective"], dtype=np.float64))
        return best

    def update(self) -> bool:
        """Reads the archive after an inner iteration; True when the loop should stop."""
        best = self.block_bests()
        new_block = bool(np.any(np.isfinite(best) & ~np.isfinite(self.best)))
        known = np.isfinite(self.best)
        risen = bool(np.any(best[known] - self.best[known] > self.tol))
        self.still = 0 if (new_block or risen) else self.still + 1
        self.best = best
        # An archive that stays empty (every prediction below threshold_min) stops too: the
        # outer loop then evaluates uniform samples (docs/deviations.md §9).
        return self.still >= self.patience
