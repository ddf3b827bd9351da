"""The evaluation function run in-process or on Dask workers.

It lives in an importable module (not ``__main__``) so Dask pickles it by reference and the
per-process domain cache (PyBullet client, loaded URDF) survives between tasks
(`docs/libraries.md` §6.2, "big pitfall").
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from typing import Any

import numpy as np

from sasgen.domains.base import Domain, ScenarioResult

__all__ = ["get_domain", "evaluate_chunk", "ScenarioTimeout"]

_DOMAINS: dict[str, Domain] = {}


class ScenarioTimeout(BaseException):
    """A scenario ran past the per-scenario wall-clock limit.

    A BaseException so that the domain's own ``except Exception`` (crash handling) does not
    swallow it.
    """


def _key(domain_cfg: dict) -> str:
    return json.dumps(domain_cfg, sort_keys=True, default=str)


def get_domain(domain_cfg: dict) -> Domain:
    """The domain for ``domain_cfg`` (a plain dict), built once per process."""
    key = _key(domain_cfg)
    domain = _DOMAINS.get(key)
    if domain is None:
        from sasgen.domains import build_domain

        os.environ.setdefault("OMP_NUM_THREADS", "1")
        domain = build_domain(domain_cfg)
        _DOMAINS[key] = domain
    return domain


def _alarm(signum: int, frame: Any) -> None:  # pragma: no cover - signal handler
    raise ScenarioTimeout()


def _evaluate_one(
    domain: Domain, solution: np.ndarray, seed: int, record: bool, timeout_s: float
) -> ScenarioResult:
    use_alarm = (
        timeout_s > 0
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if use_alarm:
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, timeout_s)
    start = time.perf_counter()
    try:
        result = domain.evaluate(solution, seed=int(seed), record=record)
    except ScenarioTimeout:
        result = ScenarioResult.failure(
            f"timeout: scenario ran past {timeout_s:g} s", scenario=np.asarray(solution)
        )
    finally:
        if use_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    result.info.setdefault("wall_s", time.perf_counter() - start)
    return result


def evaluate_chunk(
    domain_cfg: dict,
    solutions: np.ndarray,
    seeds: np.ndarray,
    record: bool = False,
    timeout_s: float = 0.0,
) -> list[ScenarioResult]:
    """Evaluates a chunk of solutions with the cached domain of this process."""
    domain = get_domain(domain_cfg)
    return [
        _evaluate_one(domain, sol, seed, record, timeout_s)
        for sol, seed in zip(np.asarray(solutions), np.asarray(seeds))
    ]
