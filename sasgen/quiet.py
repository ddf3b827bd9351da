"""Keeps third-party C code's terminal output off the user's terminal.

PyBullet prints ``pybullet build time: ...`` when imported and ``argv[0]=`` when a client
connects, straight from C to file descriptors 1 and 2, where Python's ``sys.stdout`` and
``warnings`` filters cannot reach.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
from types import ModuleType

__all__ = ["import_pybullet", "quiet_c_output"]


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)  # C stdio buffers (stdout to a pipe is fully buffered)
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def quiet_c_output() -> Iterator[None]:
    """Sends what is written to file descriptors 1 and 2 inside the block to ``/dev/null``.

    Python output is flushed first and C stdio buffers before the descriptors are restored, so
    nothing written inside leaks out later. Use it only around short calls: anything another
    thread writes meanwhile is dropped too.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    saved: list[tuple[int, int]] = []
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
            except OSError:  # not open in this process
                continue
            os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_stdio()
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


def import_pybullet() -> ModuleType:
    """``import pybullet`` without its build-time banner."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    with quiet_c_output():
        import pybullet
    return pybullet
