"""Surrogate accuracy on a dataset (`docs/surrogate.md` §6, paper Table 1, App. B.1).

The test set of a pair (A, B) is the surrogate dataset of run A (inputs = the solutions as fed
to the model, targets = ``[regularized objective / N, m1, m2]``), the model is the final
surrogate of run B. Errors: MAE of the objective in the objective's own units (× N), MAE of each
measure, the fraction of predictions whose final-archive cell (2-D ``index_of``) equals the
true one, and the mean Manhattan distance between the predicted and true cells.

The loaders read a run's files with :mod:`sasgen.surrogates` (``SurrogateModel`` +
``load_state_dict``, ``SurrogateDataset.load``); they are injectable so the arithmetic is
testable on its own. The errors are :func:`sasgen.surrogates.metrics.prediction_errors`, the
same computation as the runs' ``surrogate/...`` metrics.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from sasgen.surrogates.metrics import prediction_errors

__all__ = [
    "DatasetLoader",
    "ModelLoader",
    "Predictor",
    "load_dataset",
    "load_surrogate",
    "predict_batched",
    "prediction_errors",
]

class Predictor(Protocol):
    """Anything with ``predict(inputs (n, d)) -> (n, 1 + M)`` = ``[objective / N, m1, ..., mM]``."""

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
    from sasgen.surrogates.model import state_measures

    state = load_model_file(path)
    model = SurrogateModel(
        solution_dim=int(state["solution_dim"]),
        occupancy_channels=int(state["occupancy_channels"]),
        objective_norm=float(state["objective_norm"]),
        cfg=state.get("config"),
        device=device,
        seed=int(state.get("seed", 0)),
        num_measures=state_measures(state),
    )
    model.load_state_dict(state)
    return model


def load_model_file(path: str | os.PathLike) -> dict:
    """The state dict of a ``model.pt`` file, unpickled with ``weights_only=True``."""
    import torch

    return torch.load(os.fspath(path), map_location="cpu", weights_only=True)


def load_dataset(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Loads a run's surrogate dataset (``surrogate/dataset.npz``) as ``(inputs, targets)``."""
    from sasgen.surrogates import SurrogateDataset

    ds = SurrogateDataset.load(os.fspath(path))
    return np.asarray(ds.inputs, dtype=np.float64), np.asarray(ds.targets, dtype=np.float64)


def predict_batched(model: Predictor, inputs: np.ndarray, batch_size: int = 1000) -> np.ndarray:
    """``model.predict`` in batches (DSAGE's ``prediction_plots.py`` used 1000), ``(n, 1 + M)``
    (an empty input gives ``(0, 1 + M)`` when the model says its M, else ``(0, 3)``)."""
    out = []
    for i in range(0, len(inputs), max(int(batch_size), 1)):
        pred = model.predict(np.array(inputs[i : i + batch_size], copy=True))
        out.append(np.asarray(pred, dtype=np.float64).reshape(len(inputs[i : i + batch_size]), -1))
    if out:
        return np.concatenate(out)
    return np.empty((0, 1 + int(getattr(model, "num_measures", 2))))
