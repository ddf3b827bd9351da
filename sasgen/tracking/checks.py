"""Whether the tracking server answers, before a run creates anything (``tracking.uri``)."""

from __future__ import annotations

from urllib.parse import urlparse

from sasgen.config import require
from sasgen.net import SERVICE_TIMEOUT_S, host_port, reachable

__all__ = ["check_tracking_server"]


def check_tracking_server(uri: str) -> None:
    """An http(s) tracking server must accept a connection within a few seconds.

    Raises:
        ConfigError: On ``tracking.uri``, naming the server and why it cannot be reached.
    """
    parsed = urlparse(uri)
    if parsed.scheme not in ("http", "https"):
        return
    host, port = host_port(uri, "tracking.uri", 443 if parsed.scheme == "https" else 80)
    err = reachable(host, port)
    require(err is None, "tracking.uri", f"cannot reach the tracking server {host}:{port} "
            f"within {SERVICE_TIMEOUT_S:g} s ({err})")
