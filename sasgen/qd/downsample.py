"""Downsampling of a surrogate archive before real evaluation (`docs/algorithms.md` §4.4).

The surrogate archive's grid is split into blocks of ``scales = dims // downsample_dims``
cells; from every block with at least one elite ONE elite is drawn uniformly at random. The
picks are returned in block order (row-major over the downsample grid), which is the iteration
order of the reference's fresh downsample archive.
"""

from __future__ import annotations

import numpy as np

__all__ = ["block_index", "downsample_elites", "evaluation_batch"]


def block_index(archive, index: np.ndarray, downsample_dims) -> np.ndarray:
    """Int index of the downsample block of each archive cell ``index`` (row-major).

    Args:
        archive: A pyribs GridArchive (the surrogate archive).
        index: Int cell indices of the archive, e.g. ``archive.index_of(measures)``.
        downsample_dims: Downsample grid dims, one per archive dim.
    """
    dims = np.asarray(archive.dims)
    ddims = np.asarray(downsample_dims)
    if ddims.shape != dims.shape:
        raise ValueError(f"downsample_dims {ddims.tolist()} must have one entry per archive dim {dims.tolist()}")
    scales = np.maximum(dims // ddims, 1)
    grid = np.asarray(archive.int_to_grid_index(np.asarray(index))).reshape(-1, len(dims))
    block_grid = np.minimum(grid // scales, ddims - 1)
    return np.ravel_multi_index(tuple(block_grid.T), tuple(ddims))


def downsample_elites(
    archive, downsample_dims, rng: np.random.Generator
) -> dict[str, np.ndarray]:
    """Picks one uniformly drawn elite per occupied block of the downsample grid.

    Args:
        archive: A pyribs GridArchive (the surrogate archive).
        downsample_dims: Downsample grid dims, one per archive dim (each divides nothing
            special: ``scales = dims // downsample_dims`` as in the reference).
        rng: Generator for the uniform draws.

    Returns:
        Dict with ``solution`` (k, d), ``objective`` (k,), ``measures`` (k, m) and ``block``
        (k,) = the int index of the downsample block of each pick, sorted by block.
    """
    data = archive.data(["solution", "objective", "measures", "index"])
    block = block_index(archive, data["index"], downsample_dims)
    if len(block) == 0:
        empty = np.empty(0)
        return {"solution": np.empty((0, archive.solution_dim)), "objective": empty,
                "measures": np.empty((0, len(archive.dims))), "block": empty.astype(int),
                "index": empty.astype(int)}
    order = np.lexsort((data["index"], block))  # by block, ties by cell index: deterministic
    block_sorted = block[order]
    starts = np.flatnonzero(np.r_[True, block_sorted[1:] != block_sorted[:-1]])
    ends = np.r_[starts[1:], len(order)]
    picks = np.array([order[s + rng.integers(e - s)] for s, e in zip(starts, ends)])
    return {
        "solution": data["solution"][picks],
        "objective": data["objective"][picks],
        "measures": data["measures"][picks],
        "block": block[picks],
        "index": data["index"][picks],
    }


def evaluation_batch(picks: dict[str, np.ndarray], archive, n: int | None) -> np.ndarray:
    """The solutions an outer iteration evaluates for real (``algo.evals_per_itr``).

    ``n = None`` is the paper's rule: every downsample pick, in block order. Otherwise exactly
    ``n`` solutions while the surrogate archive holds that many elites: the downsample picks
    first, by predicted objective (highest first; ties in block order), cut to ``n``; then, if
    fewer than ``n``, the archive's other elites by predicted objective (ties by cell index).
    No random draw is made, so the run's generator is unaffected.

    Args:
        picks: :func:`downsample_elites` of ``archive``.
        archive: The surrogate archive.
        n: Real evaluations per outer iteration, or ``None``.
    """
    if n is None:
        return picks["solution"]
    order = np.argsort(-picks["objective"], kind="stable")[:n]
    chosen = picks["solution"][order]
    if len(chosen) >= n:
        return chosen
    data = archive.data(["solution", "objective", "index"])
    rest = ~np.isin(data["index"], picks["index"])
    idx, obj, sol = data["index"][rest], data["objective"][rest], data["solution"][rest]
    more = np.lexsort((idx, -obj))[: n - len(chosen)]
    return np.concatenate([chosen, sol[more]], axis=0)
