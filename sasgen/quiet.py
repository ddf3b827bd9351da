"""Keeps third-party code's output off the user's terminal.

PyBullet prints ``pybullet build time: ...`` when imported and ``argv[0]=`` when a client
connects, straight from C to file descriptors 1 and 2, where Python's ``sys.stdout`` and
``warnings`` filters cannot reach (:func:`quiet_c_output`). A domain plugin's simulator may set
up logging on import (the root logger at DEBUG, a file handler in the working folder):
:func:`preserve_logging` puts the process's logging back as it was.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import sys
from collections.abc import Iterator
from types import ModuleType
from typing import Any

__all__ = ["import_pybullet", "preserve_logging", "quiet_c_output"]

_log = logging.getLogger(__name__)


@contextlib.contextmanager
def preserve_logging(what: str) -> Iterator[None]:
    """Restores the root logger's level and handlers, and the levels of the loggers that
    existed before, after the block (importing, building or warming up a domain plugin).

    A handler the block added to the root logger is removed and closed (so a file handler
    stops writing), and a line at INFO level names ``what`` changed it. Loggers the block
    created keep their own settings; only their reach into the root's handlers goes.
    """
    root = logging.getLogger()
    level, handlers = root.level, list(root.handlers)
    levels = {name: lg.level for name, lg in logging.root.manager.loggerDict.items()
              if isinstance(lg, logging.Logger)}
    disabled = logging.root.manager.disable
    try:
        yield
    finally:
        added = [h for h in root.handlers if h not in handlers]
        changed = root.level != level or added or [h for h in handlers if h not in root.handlers]
        for h in added:
            root.removeHandler(h)
            with contextlib.suppress(Exception):
                h.close()
        for h in handlers:
            if h not in root.handlers:
                root.addHandler(h)
        root.setLevel(level)
        for name, lv in levels.items():
            lg = logging.root.manager.loggerDict.get(name)
            if isinstance(lg, logging.Logger) and lg.level != lv:
                lg.setLevel(lv)
                changed = True
        if logging.root.manager.disable != disabled:
            logging.disable(disabled)
            changed = True
        if changed:
            _log.info("%s changed the process's logging (root level, handlers or logger "
                      "levels); restored", what)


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


def open_direct_client(owner: object) -> Any:
    """A PyBullet DIRECT ``BulletClient`` for ``owner``, connected quietly, that is closed
    when ``owner`` is collected or, at the latest, when the interpreter exits.

    PyBullet's own ``BulletClient.__del__`` disconnects during interpreter shutdown, when the
    ``pybullet`` module may already be gone, and prints ``Exception ignored in: ...
    BulletClient.__del__`` tracebacks; a ``weakref.finalize`` runs before that teardown.
    """
    import weakref

    from pybullet_utils import bullet_client

    pybullet = import_pybullet()
    with quiet_c_output():  # the connect prints argv[0]=
        client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    weakref.finalize(owner, close_client, client)
    return client


def close_client(client: Any) -> None:
    """Disconnects a ``BulletClient`` once (its ``__del__`` then has nothing left to do)."""
    if client is not None and getattr(client, "_client", -1) >= 0:
        with contextlib.suppress(Exception):
            client.disconnect()
        client._client = -1
