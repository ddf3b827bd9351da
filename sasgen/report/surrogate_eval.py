"""Surrogate accuracy on a dataset (`search.md` §9, paper Table 1, App. B.1).

The test set of a pair (A, B) is the surrogate dataset of run A (inputs = the solutions as fed
to the model, targets = ``[regularized objective / N, m1, m2]``), the model is the final
surrogate of run B. Errors: MAE of the objective in the objective's own units (× N), MAE of each
measure, the fraction of predictions whose final-archive cell (2-D ``index_of``) equals the
true one, and the mean Manhattan distance between the predicted and true cells.

The loaders adapt to :mod:`sasgen.surrogates` (``SurrogateModel.load`` + ``predict``,
``SurrogateDataset.load``); they are injectable so the arithmetic is testable on its own.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

__all__ = [
    "DatasetLoader",
    "ModelLoader",
    "Predictor",
    "dataset_arrays",
    "load_dataset",
    "load_surrogate",
    "predict_batched",
    "prediction_errors",
]

#: Candidate names of the input / target arrays of a saved dataset (attribute or npz key).
_INPUT_KEYS = ("inputs", "solutions", "x", "input", "X")
_TARGET_KEYS = ("targets", "outputs", "y", "output", "Y")


class Predictor(Protocol):
    """Anything with ``predict(inputs (n, d)) -> (n, 3)`` = ``[objective / N, m1, m2]``."""

    def predict(self, inputs: np.ndarray) -> Any: ...


ModelLoader = Callable[[str | os.PathLike, str], Predictor]
DatasetLoader = Callable[[str | os.PathLike], tuple[np.ndarray, np.ndarray]]


def load_surrogate(path: str | os.PathLike, device: str = "cpu") -> Predictor:
    """Loads a run's final surrogate (``surrogate/model.pt``, written by ``SurrogateModel.save``).

    The file carries the model layout (``solution_dim``, ``occupancy_channels``,
    ``objective_norm``, ``seed``) and its ``config``, so the model is rebuilt from the file alone
    and the weights restored with ``load_state_dict``. It is read with ``weights_only=True``:
    a file downloaded from another run can hold tensors and plain values, never code.
    """
    from sasgen.surrogates import SurrogateModel

    state = load_model_file(path)
    model = SurrogateModel(
        solution_dim=int(state["solution_dim"]),
        occupancy_channels=int(state["occupancy_channels"]),
        objective_norm=float(state["objective_norm"]),
        cfg=state.get("config"),
        device=device,
        seed=int(state.get("seed", 0)),
    )
    model.load_state_dict(state)
    return model


def load_model_file(path: str | os.PathLike) -> dict:
    """The state dict of a ``model.pt`` file, unpickled with ``weights_only=True``."""
    import torch

    return torch.load(os.fspath(path), map_location="cpu", weights_only=True)


def _pick(source: Any, keys: Sequence[str]) -> np.ndarray | None:
    for key in keys:
        value = source.get(key) if isinstance(source, dict) else getattr(source, key, None)
        if value is not None and not callable(value):
            return np.asarray(value, dtype=np.float64)
    return None


def dataset_arrays(dataset: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(inputs (n, d), targets (n, 3))`` of a ``SurrogateDataset`` or an npz mapping.

    Tries an ``arrays()`` method first, then attributes / keys named like
    ``inputs``/``solutions`` and ``targets``/``outputs``.

    Raises:
        KeyError: When neither can be found.
    """
    arrays = getattr(dataset, "arrays", None)
    if callable(arrays):
        got = arrays()
        if isinstance(got, dict):
            dataset = got
        elif isinstance(got, (tuple, list)) and len(got) >= 2:
            return np.asarray(got[0], dtype=np.float64), np.asarray(got[-1], dtype=np.float64)
    inputs, targets = _pick(dataset, _INPUT_KEYS), _pick(dataset, _TARGET_KEYS)
    if inputs is None or targets is None:
        names = list(dataset.keys()) if isinstance(dataset, dict) else \
            [n for n in dir(dataset) if not n.startswith("_")]
        raise KeyError(f"cannot find inputs/targets in the surrogate dataset (has {names})")
    return inputs, targets


def load_dataset(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Loads a run's surrogate dataset (``surrogate/dataset.npz``) as ``(inputs, targets)``.

    Uses ``SurrogateDataset.load`` when :mod:`sasgen.surrogates` provides it, otherwise reads
    the npz file directly.
    """
    try:
        from sasgen.surrogates import SurrogateDataset
    except ImportError:
        try:
            from sasgen.surrogates.dataset import SurrogateDataset
        except ImportError:
            SurrogateDataset = None  # noqa: N806
    if SurrogateDataset is not None and hasattr(SurrogateDataset, "load"):
        return dataset_arrays(SurrogateDataset.load(os.fspath(path)))
    with np.load(os.fspath(path), allow_pickle=False) as z:
        return dataset_arrays({k: z[k] for k in z.files})


def predict_batched(model: Predictor, inputs: np.ndarray, batch_size: int = 1000) -> np.ndarray:
    """``model.predict`` in batches (DSAGE's ``prediction_plots.py`` used 1000), ``(n, 3)``."""
    out = []
    for i in range(0, len(inputs), max(int(batch_size), 1)):
        pred = model.predict(np.array(inputs[i : i + batch_size], copy=True))
        if hasattr(pred, "detach"):
            pred = pred.detach().cpu().numpy()
        out.append(np.asarray(pred, dtype=np.float64).reshape(len(inputs[i : i + batch_size]), -1))
    return np.concatenate(out) if out else np.empty((0, 3))


def prediction_errors(
    predicted: np.ndarray,
    targets: np.ndarray,
    *,
    objective_norm: float,
    archive: Any,
    measure_names: Sequence[str],
) -> dict[str, float]:
    """Errors of predictions against targets, both ``[objective / N, m1, m2]`` rows.

    Args:
        predicted: ``(n, 3)`` model outputs.
        targets: ``(n, 3)`` true values.
        objective_norm: N (objective MAE is reported as ``N · mean|Δ|``).
        archive: The final archive (pyribs ``GridArchive``) whose cells are compared.
        measure_names: Names of the two measures (keys ``mae_<name>``).

    Returns:
        ``mae_objective``, ``mae_<measure>`` per measure, ``cell_hit``, ``cell_manhattan``,
        ``n`` (test points) and ``n_finite`` (points with finite predicted measures).
    """
    pred = np.asarray(predicted, dtype=np.float64)
    true = np.asarray(targets, dtype=np.float64)
    if pred.shape != true.shape:
        raise ValueError(f"predictions {pred.shape} and targets {true.shape} differ in shape")
    out = {"n": float(len(true)),
           "mae_objective": float(np.mean(np.abs(pred[:, 0] - true[:, 0])) * objective_norm)}
    for j, name in enumerate(measure_names):
        out[f"mae_{name}"] = float(np.mean(np.abs(pred[:, 1 + j] - true[:, 1 + j])))
    finite = np.all(np.isfinite(pred[:, 1:]), axis=1) & np.all(np.isfinite(true[:, 1:]), axis=1)
    out["n_finite"] = float(finite.sum())
    if finite.any():
        p_idx = np.asarray(archive.int_to_grid_index(archive.index_of(pred[finite, 1:])))
        t_idx = np.asarray(archive.int_to_grid_index(archive.index_of(true[finite, 1:])))
        out["cell_hit"] = float(np.mean(np.all(p_idx == t_idx, axis=1)))
        out["cell_manhattan"] = float(np.mean(np.abs(p_idx - t_idx).sum(axis=1)))
    else:
        out["cell_hit"] = out["cell_manhattan"] = float("nan")
    return out
