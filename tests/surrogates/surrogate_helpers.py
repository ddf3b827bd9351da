"""Shared helpers of the surrogate tests: synthetic data and small fake domains."""

from __future__ import annotations

import numpy as np
import torch

TELEOP_LO = [0.52, -0.08, 0.52, -0.08] + [-0.05] * 5
TELEOP_HI = [0.68, 0.18, 0.68, 0.18] + [0.05] * 5


def random_grids(rng: np.random.Generator, n: int, channels: int) -> np.ndarray:
    """Normalized random occupancy grids ``(n, C, 32, 32)`` (each channel sums to 1)."""
    g = rng.random((n, channels, 32, 32)) ** 4
    return g / g.sum(axis=(2, 3), keepdims=True)


def synthetic(rng: np.random.Generator, n: int, dim: int, channels: int):
    """Inputs, grids and smooth targets that a small net can learn."""
    x = rng.uniform(-1, 1, size=(n, dim))
    grids = random_grids(rng, n, channels)
    y = np.stack([0.5 * x[:, 0] + 0.2 * x[:, 1] ** 2, np.abs(x[:, 2]), 0.3 * x[:, 3]], axis=1)
    return x, grids, y


def randomize_batchnorm(*modules: torch.nn.Module, seed: int = 0) -> None:
    """Gives every BatchNorm non-trivial running statistics and affine parameters."""
    gen = torch.Generator().manual_seed(seed)
    for module in modules:
        for m in module.modules():
            if isinstance(m, (torch.nn.BatchNorm1d, torch.nn.BatchNorm2d)):
                n = m.num_features
                m.running_mean.copy_(torch.rand(n, generator=gen) * 2 - 1)
                m.running_var.copy_(torch.rand(n, generator=gen) * 1.5 + 0.5)
                m.weight.data.copy_(torch.rand(n, generator=gen) + 0.5)
                m.bias.data.copy_(torch.rand(n, generator=gen) - 0.5)


class TeleopLikeDomain:
    """Clip-penalty regularization (`docs/algorithms.md` §7), no extra measures, identity input."""

    solution_dim = 9
    occupancy_channels = 1
    objective_norm = 10.0

    def surrogate_input(self, s):
        return s

    def surrogate_regularization(self, s):
        lo = torch.as_tensor(TELEOP_LO, dtype=s.dtype)
        hi = torch.as_tensor(TELEOP_HI, dtype=s.dtype)
        v = torch.clamp(lo - s, min=0.0) + torch.clamp(s - hi, min=0.0)
        return v[:, [0, 2]].sum(1) ** 2 + v[:, [1, 3]].sum(1) ** 2 + v[:, 4:].sum(1) ** 2

    def surrogate_extra_measures(self, s):
        return s[:, :0]


class CollabLikeDomain:
    """Zeroes entries 0, 3, 6 in place, smooth regularization, 3 extra measures."""

    occupancy_channels = 2
    objective_norm = 100.0

    def __init__(self, solution_dim: int = 9):
        self.solution_dim = solution_dim

    def surrogate_input(self, s):
        s[:, [0, 3, 6]] = 0  # in place, like the real domain may do
        return s

    def surrogate_regularization(self, s):
        xs, ys = s[:, [1, 4, 7]], s[:, [2, 5, 8]]
        return ((xs - 0.6) ** 2 + 0.5 * (ys - 0.05) ** 2).sum(1) + 0.1 * torch.sin(s[:, 0])

    def surrogate_extra_measures(self, s):
        xs = s[:, [1, 4, 7]]
        return torch.stack([xs[:, 0] - 0.52, 2.0 * xs[:, 1], xs[:, 2] ** 2], dim=1)


def _paper_architecture() -> dict:
    from sasgen.config import surrogate_settings

    arch = surrogate_settings({"model": "occupancy"})["architecture"]
    arch["mlp"] = surrogate_settings({"model": "mlp"})["architecture"]["mlp"]
    return arch


PAPER_ARCH = _paper_architecture()
"""The paper's layer sizes, read from ``conf/surrogate/{occupancy,mlp}.yaml`` (their one home)."""


def occ_net(*, solution_dim: int, channels: int):
    """The paper's occupancy net."""
    from sasgen.surrogates.networks import OccupancyNet

    return OccupancyNet.from_config(PAPER_ARCH["occupancy"], solution_dim=solution_dim,
                                    channels=channels)


def pred_net(*, solution_dim: int, channels: int, fusion: str = "auto"):
    """The paper's downstream predictor (``fusion`` forced when not ``auto``)."""
    from sasgen.surrogates.networks import PredictNet

    return PredictNet.from_config({**PAPER_ARCH["predictor"], "fusion": fusion},
                                  solution_dim=solution_dim, channels=channels)


def mlp_net(*, solution_dim: int):
    """The paper's no-occupancy ablation net."""
    from sasgen.surrogates.networks import MLPNet

    return MLPNet.from_config(PAPER_ARCH["mlp"], solution_dim=solution_dim)


def full_function(scorer, raw):
    """The scored outputs as one ``(B, 1 + measure_dim)`` array."""
    obj, meas, _ = scorer.score(raw)
    return np.concatenate([obj[:, None], meas], axis=1)


def finite_difference_jacobian(scorer, raw, shape, h=1e-6):
    """Central differences of :func:`full_function`, shape ``(B, 1 + measure_dim, d)``."""
    fd = np.zeros(shape)
    for j in range(raw.shape[1]):
        plus, minus = raw.copy(), raw.copy()
        plus[:, j] += h
        minus[:, j] -= h
        fd[:, :, j] = (full_function(scorer, plus) - full_function(scorer, minus)) / (2 * h)
    return fd
