"""One progress bar per run: evaluations done of the budget and the current QD-score.

The bar advances as evaluations finish (:meth:`Progress.advance`, called by the evaluators
as each chunk of a batch completes, through ``Evaluator.progress``), and log records written while it is shown go
above it (:meth:`Progress.logging`) instead of into it.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator

__all__ = ["Progress"]


class Progress:
    """A tqdm bar that is silent when stderr is not a terminal (or when disabled).

    Args:
        total: The evaluation budget.
        enabled: Show the bar at all (``progress`` config key).
        desc: Label, e.g. ``"cma_mae/teleop s1"``.
        initial: Evaluations already done (resume).
        file: Where the bar goes (default ``sys.stderr``; shown only if it is a terminal).
    """

    def __init__(self, *, total: int, enabled: bool = True, desc: str = "", initial: int = 0,
                 file=None):
        self._bar = None
        self._lock = threading.Lock()
        stream = sys.stderr if file is None else file
        if enabled and stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit="eval",
                             dynamic_ncols=True, file=stream)

    @property
    def active(self) -> bool:
        return self._bar is not None

    @property
    def n(self) -> int:
        """Evaluations shown as done."""
        return 0 if self._bar is None else int(self._bar.n)

    def advance(self, n: int) -> None:
        """``n`` more evaluations finished (thread-safe; never past the total)."""
        with self._lock:
            bar = self._bar
            if bar is not None:
                bar.update(max(0, min(int(n), int(bar.total) - int(bar.n))))

    def set(self, done: int, **postfix: float) -> None:
        """Sets the count to ``done`` (an outer iteration ended) and shows ``postfix`` values."""
        with self._lock:
            bar = self._bar
            if bar is not None:
                if postfix:
                    bar.set_postfix({k: f"{v:.4g}" for k, v in postfix.items()}, refresh=False)
                bar.update(int(done) - int(bar.n))

    def update(self, n: int, **postfix: float) -> None:
        """``n`` more evaluations and new ``postfix`` values."""
        self.set(self.n + int(n), **postfix)

    @contextlib.contextmanager
    def logging(self) -> Iterator[None]:
        """While the bar is shown, console log handlers write above it, not into its line;
        Python warnings go through logging (``py.warnings``) meanwhile, so they do too."""
        if self._bar is None:
            yield
            return
        import logging

        from tqdm.contrib.logging import logging_redirect_tqdm

        logging.captureWarnings(True)
        try:
            with logging_redirect_tqdm(tqdm_class=type(self._bar)):
                yield
        finally:
            logging.captureWarnings(False)

    def close(self) -> None:
        with self._lock:
            if self._bar is not None:
                self._bar.close()
                self._bar = None
