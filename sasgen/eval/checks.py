"""Whether the Dask scheduler answers, before a run creates anything (``eval=dask``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sasgen.config import choice, require
from sasgen.net import SERVICE_TIMEOUT_S, host_port, reachable

__all__ = ["check_scheduler"]


def check_scheduler(e: Any) -> None:
    """The scheduler of ``eval.address`` / ``eval.scheduler_file`` must accept a connection
    within a few seconds (a LocalCluster, no address, needs nothing).

    Raises:
        ConfigError: On the key that names the scheduler.
    """
    if choice(e.kind) != "dask":
        return
    address = e.address
    if e.scheduler_file:
        sf = Path(str(e.scheduler_file))
        require(sf.is_file(), "eval.scheduler_file", f"no scheduler file {sf}")
        try:
            address = json.loads(sf.read_text())["address"]
        except (OSError, ValueError, KeyError) as exc:
            require(False, "eval.scheduler_file", f"{sf} is not a Dask scheduler file ({exc})")
    if address:
        key = "eval.scheduler_file" if e.scheduler_file else "eval.address"
        host, port = host_port(str(address), key)
        err = reachable(host, port)
        require(err is None, key, f"cannot reach the Dask scheduler {host}:{port} within "
                f"{SERVICE_TIMEOUT_S:g} s ({err})")
