"""Reachability of a service address within a few seconds (tracking server, Dask scheduler):
the network side of the service checks (:mod:`sasgen.tracking.checks`, :mod:`sasgen.eval.checks`),
kept out of :mod:`sasgen.config`, whose checks look at values only."""

from __future__ import annotations

import socket
from urllib.parse import urlparse

from sasgen.config import require

__all__ = ["SERVICE_TIMEOUT_S", "host_port", "reachable"]

SERVICE_TIMEOUT_S = 3.0


def reachable(host: str, port: int) -> str | None:
    """None when ``host:port`` accepts a connection within :data:`SERVICE_TIMEOUT_S`, else why not."""
    try:
        with socket.create_connection((host, port), timeout=SERVICE_TIMEOUT_S):
            return None
    except OSError as exc:
        return f"{type(exc).__name__}: {exc}"


def host_port(address: str, key: str, default_port: int | None = None) -> tuple[str, int]:
    """``(host, port)`` of an address; a :class:`~sasgen.config.ConfigError` on ``key`` if none."""
    parsed = urlparse(address if "://" in address else f"tcp://{address}")
    require(bool(parsed.hostname), key, f"{address!r} is not an address (e.g. tcp://host:8786)")
    try:
        port = parsed.port or default_port
    except ValueError:
        port = None
    require(port is not None, key, f"{address!r} has no port (e.g. tcp://host:8786)")
    return parsed.hostname, int(port)
