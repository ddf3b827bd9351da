"""How long the rest of a SAS / DSAS run takes, from the costs measured on this machine.

The outer loop (paper App. A, Algorithm 1) repeats three phases until the budget is spent: a
retrain on every evaluation so far, ``inner_itrs`` iterations on the surrogate, and the real
evaluation of up to one pick per downsample block. With the seconds per evaluation, per inner
iteration and per training row-epoch measured on the run's own first iterations, the seconds
left follow by summing those phases over the outer iterations still to come; the retrain
grows with the dataset (every epoch visits every row). The progress bar's ETA and the
paper-scale projection line (``python -m sasgen``) both come from :func:`outer_loop_seconds`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["outer_loop_seconds", "inner_iterations_of_run", "is_surrogate_run",
           "surrogate_runs_on_cpu"]


def outer_loop_seconds(
    *, left_evals: int, dataset_size: int, picks: int, inner_itrs: int, eval_s: float,
    inner_s: float, train_s: Callable[[int], float], phase: str | None = None,
    phase_left_s: float = 0.0,
) -> float:
    """Seconds until the budget is spent.

    Args:
        left_evals: Real evaluations still to run after those of the current phase (for an
            ``evaluate`` phase: after its whole batch).
        dataset_size: Evaluations in the dataset now.
        picks: Real evaluations per outer iteration (at most one per downsample block).
        inner_itrs: Inner iterations per outer iteration.
        eval_s: Seconds per real evaluation.
        inner_s: Seconds per inner iteration.
        train_s: Seconds of one retrain on ``n`` samples.
        phase: The phase the current outer iteration is in (``train``, ``inner`` or
            ``evaluate``), ``None`` between outer iterations.
        phase_left_s: Seconds left of that phase.
    """
    if picks < 1:
        raise ValueError(f"picks must be >= 1, got {picks}")
    total, n, left = float(phase_left_s), int(dataset_size), max(0, int(left_evals))
    if phase in ("train", "inner"):
        if phase == "train":
            total += inner_itrs * inner_s
        k = min(picks, left)
        total += k * eval_s
        n, left = n + k, left - k
    while left > 0:
        k = min(picks, left)
        total += train_s(n) + inner_itrs * inner_s + k * eval_s
        n, left = n + k, left - k
    return total


def is_surrogate_run(cfg: Any) -> bool:
    """Whether ``cfg.algo`` is a surrogate-assisted algorithm (SAS, DSAS or a subclass)."""
    from sasgen.algorithms.registry import algorithm_class
    from sasgen.algorithms.surrogate_assisted import SurrogateAssistedSearch

    return issubclass(algorithm_class(cfg.algo), SurrogateAssistedSearch)


def inner_iterations_of_run(cfg: Any) -> int:
    """Inner iterations a SAS / DSAS run of ``cfg`` makes at the least (0 for the others):
    ``inner_itrs`` for each outer iteration after the initial ones, with one pick per
    downsample block (fewer picks mean more outer iterations)."""
    if not is_surrogate_run(cfg):
        return 0
    from sasgen.algorithms.registry import algorithm_settings

    algo = algorithm_settings(cfg.algo)  # the schema's defaults where the config has none
    blocks = 1
    for d in cfg.domain.downsample_dims:  # derived by validation where a YAML gives none
        blocks *= int(d)
    left = max(0, int(cfg.budget) - int(algo.initial_sols))
    return int(algo.inner_itrs) * -(-left // max(1, blocks))


def surrogate_runs_on_cpu(cfg: Any) -> bool:
    """Whether the run's surrogate trains and infers on the CPU (``device`` resolved)."""
    from sasgen.config import choice
    from sasgen.surrogates.device import resolve_device

    return resolve_device(choice(cfg.device)).type == "cpu"
