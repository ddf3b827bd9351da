"""Training one outer iteration ahead on the second core (``algo.pipeline``; README, "Fast
preset"; `docs/deviations.md` §13).

In the paper's outer loop (`docs/algorithms.md` §4) an outer iteration retrains the surrogate
on every evaluation so far and only then runs its inner loop, so one core trains while the
other waits. With ``algo.pipeline=process`` outer iteration k instead starts the retrain on the
data of iterations 1..k-1 in a second process, runs its inner loop and real evaluations with the
model of the previous retrain (trained on the data of iterations 1..k-2), and takes the new
model when both are done. The staleness is stated and fixed: the inner loop's model has not
seen the last outer iteration's evaluations (the first retrain, on the initial evaluations,
runs before its inner loop as in the paper). Every retrain runs single-threaded on its own
inputs (the model's state, the dataset and its generator), so where it runs does not change its
result: ``algo.pipeline=inline`` runs the same schedule in this process and gives the same
archive (``tests/algorithms/test_pipeline.py``).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import pickle
from typing import Any

from sasgen.threads import apply_threads

__all__ = ["BackgroundTrainer", "retrain"]


def retrain(payload: bytes) -> tuple[Any, dict[str, Any] | None, str | None]:
    """One retrain of the pickled ``(model, dataset)``: ``(model, losses, error)``; a
    :class:`~sasgen.surrogates.SurrogateError` comes back as its message with the model
    restored (the caller counts it as a training failure)."""
    from sasgen.surrogates import SurrogateError

    model, dataset = pickle.loads(payload)
    try:
        return model, model.train(dataset), None
    except SurrogateError as exc:
        return model, None, str(exc)


class BackgroundTrainer:
    """One retrain at a time in a single spawned, single-threaded process (started on first
    use, kept for the run); ``inline=True`` runs it in this process at :meth:`result`."""

    def __init__(self, *, inline: bool = False) -> None:
        self.inline = bool(inline)
        self._pool: cf.ProcessPoolExecutor | None = None
        self._pending: Any = None

    def submit(self, model, dataset) -> None:
        """Starts a retrain of a snapshot of ``model`` on a snapshot of ``dataset``, both
        taken now (the caller goes on using and growing them)."""
        if self._pending is not None:
            raise RuntimeError("a retrain is already running")
        payload = pickle.dumps((model, dataset), protocol=pickle.HIGHEST_PROTOCOL)
        if self.inline:
            self._pending = payload
            return
        try:
            self._pending = self._start().submit(retrain, payload)
        except cf.process.BrokenProcessPool:  # its process died while idle: a new one
            self._pool = None
            self._pending = self._start().submit(retrain, payload)

    def _start(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=1, mp_context=mp.get_context("spawn"), initializer=apply_threads,
                initargs=(1,))
        return self._pool

    def result(self) -> tuple[Any, dict[str, Any] | None, str | None]:
        """Waits for the retrain: ``(trained model, losses, error)`` as :func:`retrain`."""
        job, self._pending = self._pending, None
        if job is None:
            raise RuntimeError("no retrain is running")
        if isinstance(job, bytes):
            return retrain(job)
        try:
            return job.result()
        except cf.process.BrokenProcessPool as exc:
            # The process died (killed, out of memory): a failed retrain, not a failed run;
            # the next retrain starts a new process.
            self._pool = None
            return None, None, f"the background trainer process died ({exc})"

    def close(self) -> None:
        self._pending = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
