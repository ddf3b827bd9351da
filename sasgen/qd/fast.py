"""Inner-loop speed-ups for pyribs that leave its mathematics untouched.

pyribs' CMA-ES wraps every ``ask`` and ``tell`` in ``threadpoolctl.threadpool_limits(1)``,
which inspects the loaded BLAS libraries on each call (about 0.1 ms, i.e. ~1.6 ms of every
8-emitter inner iteration). :func:`single_blas_thread` limits BLAS to one thread ONCE for a
whole inner loop and, inside it, calls the unwrapped methods. The numbers computed are the same
(the same single BLAS thread does the same operations).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from threadpoolctl import threadpool_limits

__all__ = ["single_blas_thread"]


def _targets():
    from ribs.emitters.opt import _cma_es

    out = []
    for cls_name in ("CMAEvolutionStrategy",):
        cls = getattr(_cma_es, cls_name, None)
        if cls is None:
            continue
        for meth in ("ask", "tell"):
            fn = cls.__dict__.get(meth)
            if fn is not None and hasattr(fn, "__wrapped__"):
                out.append((cls, meth, fn))
    return out


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """Context: one BLAS thread, pyribs CMA-ES methods without per-call threadpoolctl."""
    patched = _targets()
    with threadpool_limits(limits=1, user_api="blas"):
        for cls, meth, fn in patched:
            setattr(cls, meth, fn.__wrapped__)
        try:
            yield
        finally:
            for cls, meth, fn in patched:
                setattr(cls, meth, fn)
