"""The surrogate's training data: every successful real evaluation (`docs/surrogate.md` §4).

Each entry holds the model input (the raw solution after ``domain.surrogate_input``, i.e. with
the dead collaboration entries zeroed), that scenario's OWN occupancy grids ``(C, 32, 32)`` and
the target ``[search_objective / N, m1, ..., mM]``: the regularized objective (``f - coeff *
cost``) normalized by ``N = domain.objective_norm`` and the ``M`` final-archive measures (two for
the paper's domains; the extra search measures, e.g. collaboration's workspace regions, are
never predicted). Nothing is ever subsampled or evicted.

The reference implementation's metadata bug (every grid of an evaluation batch replaced by the
batch's first grid, `docs/surrogate.md` §4) can be reproduced with ``reproduce_metadata_bug=True``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from sasgen.surrogates.networks import GRID_SIZE, PAPER_MEASURES, outputs_for

__all__ = ["SurrogateDataset"]


class SurrogateDataset:
    """Growing, in-memory dataset of ``(input, grids, target)`` triples as numpy arrays.

    Args:
        solution_dim: Length of a model input (the solution dimension).
        occupancy_channels: Occupancy grids per scenario (1 teleop, 2 collaboration). ``0`` is
            allowed for the MLP ablation (no grids stored).
        reproduce_metadata_bug: Replace all grids of one added batch by the batch's first grids,
            like the reference implementation (`docs/surrogate.md` §4). Default: off (correct).
        num_measures: Final-archive measures ``M`` of the domain (``len(domain.measures)``);
            targets have ``1 + M`` columns. Default: the paper's 2.
    """

    #: Default of pickles written before the measure count was an argument (always 2).
    num_measures = PAPER_MEASURES

    def __init__(
        self, *, solution_dim: int, occupancy_channels: int, reproduce_metadata_bug: bool = False,
        num_measures: int = PAPER_MEASURES,
    ):
        if solution_dim < 1 or occupancy_channels < 0:
            raise ValueError("solution_dim must be >= 1 and occupancy_channels >= 0")
        outputs_for(num_measures)  # raises below one measure
        self.solution_dim = int(solution_dim)
        self.occupancy_channels = int(occupancy_channels)
        self.num_measures = int(num_measures)
        self.reproduce_metadata_bug = bool(reproduce_metadata_bug)
        self._chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._len = 0

    @property
    def num_outputs(self) -> int:
        """Target columns: ``1 + num_measures``."""
        return outputs_for(self.num_measures)

    # -------------------------------------------------------------------------------- adding

    def add(self, inputs: np.ndarray, grids: np.ndarray | None, targets: np.ndarray) -> int:
        """Adds one batch (e.g. one outer iteration's successful evaluations).

        Args:
            inputs: Model inputs ``(n, solution_dim)`` (already ``domain.surrogate_input``-ed).
            grids: Occupancy grids ``(n, C, 32, 32)`` (``(n, 32, 32)`` accepted when C = 1);
                ignored (may be None) when ``occupancy_channels == 0``.
            targets: ``(n, 1 + M)`` = ``[search_objective / N, m1, ..., mM]``.

        Returns:
            Number of entries added.

        Raises:
            ValueError: On wrong shapes or non-finite values (the data would poison training).
        """
        inputs = np.asarray(inputs, dtype=np.float32).reshape(-1, self.solution_dim)
        n = inputs.shape[0]
        targets = np.asarray(targets, dtype=np.float32)
        k = self.num_outputs
        if targets.shape != (n, k):
            raise ValueError(
                f"targets must have shape ({n}, {k}) (objective + {self.num_measures} "
                f"measures), got {targets.shape}"
            )
        c = self.occupancy_channels
        if c == 0:
            grids = np.zeros((n, 0, GRID_SIZE, GRID_SIZE), dtype=np.float32)
        else:
            if grids is None:
                raise ValueError("grids are required when occupancy_channels > 0")
            grids = np.asarray(grids, dtype=np.float32)
            if c == 1 and grids.shape == (n, GRID_SIZE, GRID_SIZE):
                grids = grids[:, None]
            if grids.shape != (n, c, GRID_SIZE, GRID_SIZE):
                raise ValueError(
                    f"grids must have shape ({n}, {c}, {GRID_SIZE}, {GRID_SIZE}), got {grids.shape}"
                )
        if n == 0:
            return 0
        for name, arr in (("inputs", inputs), ("grids", grids), ("targets", targets)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"non-finite values in {name}")
        if self.reproduce_metadata_bug and c > 0:
            grids = np.broadcast_to(grids[:1], grids.shape)
        self._chunks.append((inputs.copy(), np.array(grids, copy=True), targets.copy()))
        self._cache = None
        self._len += n
        return n

    def add_results(
        self,
        domain: Any,
        solutions: np.ndarray,
        results: Sequence[Any],
    ) -> int:
        """Adds the successful results of one evaluation batch.

        Args:
            domain: The domain (``surrogate_input``, ``objective_norm``).
            solutions: RAW solutions ``(n, solution_dim)`` in the order of ``results``.
            results: :class:`~sasgen.domains.base.ScenarioResult` objects; failed ones (``ok`` is
                False) are skipped. Uses ``search_objective``, ``measures`` (the final-archive
                measures, ``num_measures`` of them) and ``occupancy``.

        Returns:
            Number of entries added.

        Raises:
            ValueError: A result whose measures are not ``num_measures`` long (a domain whose
                results disagree with its declared ``measures``).
        """
        solutions = np.asarray(solutions, dtype=np.float64).reshape(len(results), -1)
        keep = [i for i, r in enumerate(results) if r.ok]
        if not keep:
            return 0
        raw = solutions[keep].copy()
        inputs = np.asarray(domain.surrogate_input(raw), dtype=np.float64)
        norm = float(domain.objective_norm)
        m = self.num_measures
        rows = []
        for i in keep:
            measures = np.asarray(results[i].measures, dtype=np.float64).reshape(-1)
            if len(measures) != m:
                raise ValueError(
                    f"a result has {len(measures)} measures, the surrogate dataset {m} "
                    "(the domain's final-archive measures)"
                )
            rows.append([results[i].search_objective / norm, *measures])
        targets = np.array(rows, dtype=np.float64)
        grids = None
        if self.occupancy_channels > 0:
            grids = np.stack([np.asarray(results[i].occupancy) for i in keep])
        return self.add(inputs, grids, targets)

    # -------------------------------------------------------------------------------- access

    def __len__(self) -> int:
        return self._len

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._cache is None:
            if not self._chunks:
                c = self.occupancy_channels
                self._cache = (
                    np.zeros((0, self.solution_dim), np.float32),
                    np.zeros((0, c, GRID_SIZE, GRID_SIZE), np.float32),
                    np.zeros((0, self.num_outputs), np.float32),
                )
            else:
                parts = list(zip(*self._chunks))
                self._cache = tuple(np.concatenate(p, axis=0) for p in parts)  # type: ignore
                self._chunks = [self._cache]
        return self._cache

    @property
    def inputs(self) -> np.ndarray:
        """Model inputs ``(n, solution_dim)``, float32."""
        return self._arrays()[0]

    @property
    def grids(self) -> np.ndarray:
        """Occupancy grids ``(n, C, 32, 32)``, float32 (each channel sums to 1)."""
        return self._arrays()[1]

    @property
    def targets(self) -> np.ndarray:
        """Targets ``(n, 1 + M)`` = ``[search_objective / N, m1, ..., mM]``, float32."""
        return self._arrays()[2]

    # -------------------------------------------------------------------------------- persistence

    def state_dict(self) -> dict[str, Any]:
        """Plain-numpy state for checkpoints (`docs/algorithms.md` §8, ``reload_em.pkl``)."""
        inputs, grids, targets = self._arrays()
        return {
            "solution_dim": self.solution_dim,
            "occupancy_channels": self.occupancy_channels,
            "num_measures": self.num_measures,
            "reproduce_metadata_bug": self.reproduce_metadata_bug,
            "inputs": inputs.copy(),
            "grids": grids.copy(),
            "targets": targets.copy(),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restores :meth:`state_dict` output (replaces the current contents).

        A state without ``num_measures`` (written before it was recorded) has its targets'
        width minus one measures.
        """
        measures = _state_measures(state)
        if (
            int(state["solution_dim"]) != self.solution_dim
            or int(state["occupancy_channels"]) != self.occupancy_channels
            or measures != self.num_measures
        ):
            raise ValueError(
                "dataset layout mismatch (solution_dim, occupancy_channels, num_measures): "
                f"({state['solution_dim']}, {state['occupancy_channels']}, {measures}) vs "
                f"({self.solution_dim}, {self.occupancy_channels}, {self.num_measures})"
            )
        self.reproduce_metadata_bug = bool(state.get("reproduce_metadata_bug", False))
        inputs = np.asarray(state["inputs"], dtype=np.float32)
        grids = np.asarray(state["grids"], dtype=np.float32)
        targets = np.asarray(state["targets"], dtype=np.float32).reshape(-1, self.num_outputs)
        self._chunks = [(inputs.copy(), grids.copy(), targets.copy())] if len(inputs) else []
        self._cache = None
        self._len = int(inputs.shape[0])

    def save(self, path: str | os.PathLike) -> None:
        """Writes an ``.npz`` file (atomically: temporary file, then rename)."""
        path = os.fspath(path)
        tmp = f"{path}.tmp.npz"
        state = self.state_dict()
        np.savez_compressed(
            tmp,
            **{k: np.asarray(v) for k, v in state.items()},
        )
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> SurrogateDataset:
        """Reads a file written by :meth:`save`."""
        with np.load(os.fspath(path)) as data:
            state = {k: data[k] for k in data.files}
        ds = cls(
            solution_dim=int(state["solution_dim"]),
            occupancy_channels=int(state["occupancy_channels"]),
            reproduce_metadata_bug=bool(state["reproduce_metadata_bug"]),
            num_measures=_state_measures(state),
        )
        ds.load_state_dict(state)
        return ds

    @classmethod
    def concatenate(cls, datasets: Iterable[SurrogateDataset]) -> SurrogateDataset:
        """One dataset holding the entries of several (same layout), in order."""
        datasets = list(datasets)
        if not datasets:
            raise ValueError("nothing to concatenate")
        first = datasets[0]
        out = cls(
            solution_dim=first.solution_dim,
            occupancy_channels=first.occupancy_channels,
            reproduce_metadata_bug=first.reproduce_metadata_bug,
            num_measures=first.num_measures,
        )
        bug, out.reproduce_metadata_bug = out.reproduce_metadata_bug, False
        for ds in datasets:
            if len(ds):
                out.add(ds.inputs, ds.grids, ds.targets)
        out.reproduce_metadata_bug = bug
        return out


def _state_measures(state: Mapping[str, Any]) -> int:
    """Measures of a :meth:`SurrogateDataset.state_dict`: recorded, or its targets' width - 1."""
    if "num_measures" in state:
        return int(state["num_measures"])
    targets = np.asarray(state["targets"])
    return int(targets.shape[1]) - 1 if targets.ndim == 2 else PAPER_MEASURES
