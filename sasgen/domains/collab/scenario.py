"""Collaboration scenario parameters θ: layout, pre-processing, regulariser, sampling.

Layout (`docs/domains.md` §4.1, `docs/algorithms.md` §2.2): ``θ[3i]`` dead (forced to 0), ``θ[3i+1] = x_i``,
``θ[3i+2] = y_i`` for the three goals (human visiting order 0 → 1 → 2); the human-policy-search
variant appends ``θ[9] = log10`` of the softmax inverse temperature and ``θ[10]`` = human velocity
coefficient (§4.11).

The surrogate-side functions accept numpy arrays or torch tensors (``(B, D)``) and are
differentiable in torch.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from sasgen.domains.workspace import placement_regions
from sasgen.repair.regions import RegionSet

__all__ = [
    "DEAD_INDICES",
    "GOAL_X_INDICES",
    "GOAL_Y_INDICES",
    "TEMPERATURE_BOUNDS",
    "VELOCITY_BOUNDS",
    "NOMINAL_REGIONS",
    "REGION_CHOICES",
    "goal_xy",
    "zero_dead",
    "clip_human_params",
    "human_penalty",
    "scaled_x",
    "region_regularization",
    "human_regularization",
    "sample_solutions",
]

DEAD_INDICES: tuple[int, ...] = (0, 3, 6)
GOAL_X_INDICES: tuple[int, ...] = (1, 4, 7)
GOAL_Y_INDICES: tuple[int, ...] = (2, 5, 8)
#: Clip box of θ[9] (log10 inverse temperature) and θ[10] (velocity coefficient), §4.1.
TEMPERATURE_BOUNDS: tuple[float, float] = (2.5, 3.5)
VELOCITY_BOUNDS: tuple[float, float] = (0.5, 2.0)
#: Nominal (unshrunk) goal regions: random-search bounds and the surrogate regulariser (§5).
NOMINAL_REGIONS: RegionSet = placement_regions(eps=0.0)

#: How :func:`sample_solutions` picks a goal's region: per object (default) or per coordinate
#: (the reference, `docs/deviations.md` §4).
REGION_CHOICES = ("per_object", "per_coordinate")
#: Bounds of the "scaled_x" extra measure: region 0 starts at x = 0.52, region 1 ends at 0.298.
_SCALED_X_LO, _SCALED_X_HI = NOMINAL_REGIONS[0].xmin, NOMINAL_REGIONS[1].xmax


def goal_xy(theta: np.ndarray) -> np.ndarray:
    """Goal positions ``(3, 2)`` of one solution."""
    theta = np.asarray(theta)
    return np.stack([theta[list(GOAL_X_INDICES)], theta[list(GOAL_Y_INDICES)]], axis=1)


def zero_dead(solutions: Any) -> Any:
    """Copy with ``θ[0], θ[3], θ[6] := 0`` (SM ``eval_pipeline`` / ``emulation_pipeline``).

    Works on numpy arrays and torch tensors, ``(D,)`` or ``(B, D)``; differentiable.
    """
    if hasattr(solutions, "detach"):  # torch
        return solutions * _live_mask(solutions.shape[-1], solutions.dtype, solutions.device)
    out = np.array(solutions, dtype=np.float64, copy=True)
    out[..., list(DEAD_INDICES)] = 0.0
    return out


@functools.lru_cache(maxsize=8)
def _live_mask(dim: int, dtype: Any, device: Any) -> Any:
    """``(dim,)`` torch mask, 0 at :data:`DEAD_INDICES`, 1 elsewhere, on ``device``.

    Built once per dim, dtype and device and then only read: indexing a GPU tensor with a list
    would copy the index to the GPU and synchronize on every call (the DSAS Jacobian path).
    Never an inference tensor, so autograd may save it even when first built for
    ``torch.inference_mode``.
    """
    import torch

    live = np.ones(dim)
    live[list(DEAD_INDICES)] = 0.0
    with torch.inference_mode(False):
        return torch.as_tensor(live, dtype=dtype).to(device)


def _violation(z: Any, lo: float, hi: float) -> Any:
    if hasattr(z, "detach"):
        import torch

        return torch.clamp(lo - z, min=0.0) + torch.clamp(z - hi, min=0.0)
    return np.maximum(0.0, lo - z) + np.maximum(0.0, z - hi)


def clip_human_params(theta: np.ndarray) -> tuple[np.ndarray, float, float]:
    """``noisy_human_repair`` clip of θ[9], θ[10] (§4.1); returns (clipped θ, dst, dv)."""
    out = np.array(theta, dtype=np.float64, copy=True)
    dst = float(_violation(out[9], *TEMPERATURE_BOUNDS))
    dv = float(_violation(out[10], *VELOCITY_BOUNDS))
    out[9] = np.clip(out[9], *TEMPERATURE_BOUNDS)
    out[10] = np.clip(out[10], *VELOCITY_BOUNDS)
    return out, dst, dv


def human_penalty(dst: float, dv: float, *, reference: bool = True) -> float:
    """Penalty of the clipped human parameters added to the MIQP cost (§4.2, §6 item 15).

    The reference (``noisy_human_repair``) squares twice: ``(dst² + dv²)²``; with
    ``reference=False`` the surrogate-side form ``dst² + dv²`` (§5) is used instead.
    """
    base = dst * dst + dv * dv
    return base * base if reference else base


def scaled_x(x: Any) -> Any:
    """The "which region" extra measure of one goal x (`docs/algorithms.md` §2.2, `docs/domains.md` §4.2).

    ``x − 0.52`` if ``x ≥ 0.52`` (side table, ∈ [0, 0.16]); ``x − 0.298`` if ``x ≤ 0.298``
    (main table, ∈ [−0.16, 0]); otherwise x unchanged (clipped into the top bin by the archive).
    Numpy or torch; gradient 1.
    """
    if hasattr(x, "detach"):
        import torch

        return torch.where(
            x >= _SCALED_X_LO, x - _SCALED_X_LO, torch.where(x <= _SCALED_X_HI, x - _SCALED_X_HI, x)
        )
    x = np.asarray(x, dtype=np.float64)
    return np.where(
        x >= _SCALED_X_LO, x - _SCALED_X_LO, np.where(x <= _SCALED_X_HI, x - _SCALED_X_HI, x)
    )


def region_regularization(solutions: Any, regions: RegionSet = NOMINAL_REGIONS) -> Any:
    """``Σ_i min_r`` squared distance of goal i to region r's rectangle (SM ``_obj_reg``, §5).

    Args:
        solutions: ``(B, D)`` numpy array or torch tensor (raw, unrepaired θ).
        regions: Rectangles (default: the nominal collaboration regions).

    Returns:
        ``(B,)``; 0 when every goal is inside a region.
    """
    xs = solutions[:, list(GOAL_X_INDICES)]
    ys = solutions[:, list(GOAL_Y_INDICES)]
    per_region = []
    for rect in regions:
        vx = _violation(xs, rect.xmin, rect.xmax)
        vy = _violation(ys, rect.ymin, rect.ymax)
        per_region.append(vx * vx + vy * vy)
    if hasattr(solutions, "detach"):
        import torch

        return torch.stack(per_region, dim=0).min(dim=0).values.sum(dim=1)
    return np.min(np.stack(per_region, axis=0), axis=0).sum(axis=1)


def human_regularization(solutions: Any) -> Any:
    """Surrogate-side human-parameter penalty ``dst² + dv²`` (§4.11, §5), ``(B,)``."""
    dst = _violation(solutions[:, 9], *TEMPERATURE_BOUNDS)
    dv = _violation(solutions[:, 10], *VELOCITY_BOUNDS)
    return dst * dst + dv * dv


def sample_solutions(
    rng: np.random.Generator,
    n: int,
    *,
    solution_dim: int,
    regions: RegionSet = NOMINAL_REGIONS,
    region_choice: str = "per_object",
) -> np.ndarray:
    """Uniform random solutions for random search / the initial surrogate data (§2.5 search).

    ``region_choice="per_object"`` (the default): each goal picks one region uniformly, then x
    and y uniformly inside it, so every sample is inside the nominal regions (the MIQP then only
    resolves overlaps). DEVIATION from the reference (`docs/deviations.md` §4): its
    ``UniformRandomEmitter`` and ``get_initial_em_sols`` pick the region per *coordinate*, so x
    and y of a goal can come from different regions and many samples lie outside both (they
    are then repaired and penalised); ``region_choice="per_coordinate"`` does that. Dead entries
    are 0; human search samples θ[9] ∈ [2.5, 3.5] and θ[10] ∈ [0.5, 2] uniformly.
    """
    if region_choice not in REGION_CHOICES:
        raise ValueError(f"region_choice must be one of {', '.join(REGION_CHOICES)}, "
                         f"got {region_choice!r}")
    out = np.zeros((n, solution_dim))
    boxes = regions.as_array()  # (R, 4): xmin, xmax, ymin, ymax
    choice = rng.integers(0, len(regions), size=(n, 3))
    # per_coordinate: a second, independent region for every goal's y
    choice_y = choice if region_choice == "per_object" else rng.integers(0, len(regions), size=(n, 3))
    u = rng.random(size=(n, 3, 2))
    bx, by = boxes[choice], boxes[choice_y]  # (n, 3, 4)
    out[:, list(GOAL_X_INDICES)] = bx[..., 0] + u[..., 0] * (bx[..., 1] - bx[..., 0])
    out[:, list(GOAL_Y_INDICES)] = by[..., 2] + u[..., 1] * (by[..., 3] - by[..., 2])
    if solution_dim >= 11:
        out[:, 9] = rng.uniform(*TEMPERATURE_BOUNDS, size=n)
        out[:, 10] = rng.uniform(*VELOCITY_BOUNDS, size=n)
    return out
