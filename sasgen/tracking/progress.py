"""One progress bar per run: evaluations done of the budget and the current QD-score."""

from __future__ import annotations

import sys

__all__ = ["Progress"]


class Progress:
    """A tqdm bar that is silent when stderr is not a terminal (or when disabled).

    Args:
        total: The evaluation budget.
        enabled: Show the bar at all (``progress`` config key).
        desc: Label, e.g. ``"cma_mae/teleop s1"``.
        initial: Evaluations already done (resume).
    """

    def __init__(self, *, total: int, enabled: bool = True, desc: str = "", initial: int = 0):
        self._bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit="eval",
                             dynamic_ncols=True)

    @property
    def active(self) -> bool:
        return self._bar is not None

    def update(self, n: int, **postfix: float) -> None:
        if self._bar is not None:
            self._bar.update(n)
            if postfix:
                self._bar.set_postfix({k: f"{v:.4g}" for k, v in postfix.items()}, refresh=False)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
