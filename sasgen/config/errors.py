"""The config's error and its one-line checks: the lowest layer of the framework.

Every layer (the domains, the algorithms, the evaluators, the assembly of a run) reports a bad
setting with :func:`require`, which raises :class:`ConfigError` naming the key. This module
imports nothing of sasgen.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["ConfigError", "finite", "require"]


class ConfigError(ValueError):
    """A config value is out of range; the message names the key and what is allowed."""


def require(cond: bool, key: str, msg: str) -> None:
    """Raises :class:`ConfigError` ``invalid config: <key>: <msg>`` unless ``cond``."""
    if not cond:
        raise ConfigError(f"invalid config: {key}: {msg}")


def finite(x: Any) -> bool:
    """Whether ``x`` is a finite number."""
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False
