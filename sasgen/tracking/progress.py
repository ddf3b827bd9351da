"""One progress bar per run: evaluations done of the budget, the phase, the ETA, the QD-score.

The bar advances as evaluations finish (:meth:`Progress.advance`, called by the evaluators
as each chunk of a batch completes, through ``Evaluator.progress``) and shows the phase of the
outer iteration as it goes (:meth:`Progress.phase`: ``train 120/300``, ``inner 50/500``), so
it moves while SAS / DSAS train and search without evaluating. Its ETA is the algorithm's
(:meth:`~sasgen.algorithms.base.SearchAlgorithm.eta_s`, from the measured rate of each phase)
rather than tqdm's rate of evaluations, which jumps between the bursts of a surrogate run. Log
records written while the bar is shown go above it (:meth:`Progress.logging`) instead of into it.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterator

__all__ = ["Progress", "format_eta"]


def format_eta(seconds: float | None) -> str:
    """``12:51`` under an hour, ``3:02:10`` under ten hours, ``104 h`` beyond; ``?`` unknown."""
    if seconds is None or seconds != seconds:
        return "?"
    s = max(0, int(round(seconds)))
    if s >= 36_000:
        return f"{s / 3600:.0f} h"
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60:02d}:{rest % 60:02d}"


class Progress:
    """A tqdm bar that is silent when stderr is not a terminal (or when disabled).

    Args:
        total: The evaluation budget.
        enabled: Show the bar at all (``progress`` config key).
        desc: Label, e.g. ``"cma_mae/teleop s1"``.
        initial: Evaluations already done (resume).
        file: Where the bar goes (default ``sys.stderr``; shown only if it is a terminal).
        eta: Seconds left given the evaluations shown as done, ``None`` while unknown.
    """

    #: Shortest time between two redraws for a phase step (a phase may step thousands of times).
    REDRAW_S = 0.5
    BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]"

    def __init__(self, *, total: int, enabled: bool = True, desc: str = "", initial: int = 0,
                 file=None, eta: Callable[[int], float | None] | None = None):
        self._bar = None
        self._lock = threading.Lock()
        self._eta = eta
        self._phase = ""
        self._values = ""
        self._drawn = 0.0
        stream = sys.stderr if file is None else file
        if enabled and stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit="eval",
                             dynamic_ncols=True, file=stream, bar_format=self.BAR_FORMAT)
            self._redraw()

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
                bar.n += max(0, min(int(n), int(bar.total) - int(bar.n)))
                self._redraw()

    def phase(self, name: str, done: int, total: int) -> None:
        """The outer iteration's phase ``name`` has ``done`` of ``total`` units finished;
        redrawn at most every :attr:`REDRAW_S` seconds."""
        with self._lock:
            if self._bar is not None:
                self._phase = f"{name} {done}/{total}" if name != "evaluate" else "evaluate"
                if time.monotonic() - self._drawn >= self.REDRAW_S or done in (0, total):
                    self._redraw()

    def set(self, done: int, **postfix: float) -> None:
        """Sets the count to ``done`` (an outer iteration ended) and shows ``postfix`` values."""
        with self._lock:
            bar = self._bar
            if bar is not None:
                if postfix:
                    self._values = ", ".join(f"{k}={v:.4g}" for k, v in postfix.items())
                bar.n = int(done)
                self._phase = ""
                self._redraw()

    def _redraw(self) -> None:
        """Draws the bar with the ETA, the phase and the values (lock held)."""
        eta = self._eta(int(self._bar.n)) if self._eta is not None else None
        parts = [f"ETA {format_eta(eta)}"]
        parts += [p for p in (self._phase, self._values) if p]
        self._bar.set_postfix_str(", ".join(parts), refresh=True)
        self._drawn = time.monotonic()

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
