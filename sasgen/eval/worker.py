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
from sasgen.quiet import preserve_logging

__all__ = ["adopt_domain", "get_domain", "evaluate_chunk", "ScenarioTimeout"]

_DOMAINS: dict[str, Domain] = {}
#: Domains the run built in this process (:func:`adopt_domain`), not warmed up yet.
_ADOPTED: dict[str, Domain] = {}


class ScenarioTimeout(BaseException):
    """A scenario ran past the per-scenario wall-clock limit.

    A BaseException so that the domain's own ``except Exception`` (crash handling) does not
    swallow it.
    """


def _key(domain_cfg: dict) -> str:
    return json.dumps(domain_cfg, sort_keys=True, default=str)


def get_domain(domain_cfg: dict) -> Domain:
    """The domain for ``domain_cfg`` (a plain dict), built once per process.

    Its :meth:`~sasgen.domains.base.Domain.warm_up` hook runs here, once per process, before
    the first scenario's clock starts (a JIT compile or a model load never counts against
    ``eval.timeout_s``).
    """
    key = _key(domain_cfg)
    domain = _DOMAINS.get(key)
    if domain is None:
        domain = _ADOPTED.get(key)
        if domain is None:
            from sasgen.domains import build_domain

            os.environ.setdefault("OMP_NUM_THREADS", "1")
            domain = build_domain(domain_cfg)
        try:
            with preserve_logging(f"{domain.name}: warm_up()"):
                domain.warm_up()
        except Exception as exc:
            raise RuntimeError(f"{domain.name}: warm_up() failed: {exc!r}") from exc
        _ADOPTED.pop(key, None)
        _DOMAINS[key] = domain
    return domain


def adopt_domain(domain_cfg: dict, domain: Domain) -> None:
    """Makes ``domain``, built by the run from ``domain_cfg`` (a plain dict), the domain that
    evaluations in this process use (``eval.isolation=none``): the process builds no second
    one. Its warm-up still runs before the first scenario (:func:`get_domain`)."""
    key = _key(domain_cfg)
    if key not in _DOMAINS:
        _ADOPTED[key] = domain


def _alarm(signum: int, frame: Any) -> None:  # pragma: no cover - signal handler
    raise ScenarioTimeout()


def _evaluate_timed(
    domain: Domain, solution: np.ndarray, seed: int, record: bool, timeout_s: float
) -> ScenarioResult | None:
    """One evaluation under a SIGALRM limit of ``timeout_s`` (where the process can take
    one); None when it ran past the limit."""
    use_alarm = (
        timeout_s > 0
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if use_alarm:
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        return domain.evaluate(solution, seed=int(seed), record=record)
    except ScenarioTimeout:
        return None
    finally:
        if use_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)


def _evaluate_one(
    domain: Domain, solution: np.ndarray, seed: int, record: bool, timeout_s: float,
    retry_factor: float = 0.0,
) -> ScenarioResult:
    """One scenario; past ``timeout_s`` it runs once more under ``retry_factor · timeout_s``
    (``eval.timeout_retry_factor``; 0: no retry) before it counts as a timeout, so that a
    machine briefly slowed by other load does not fail a scenario that a quiet one finishes
    (a seed's archive then depends on the load only for scenarios slower than the retry's
    limit). A retried result says so in ``info["timeout_retried"]``."""
    start = time.perf_counter()
    result = _evaluate_timed(domain, solution, seed, record, timeout_s)
    retried = result is None and timeout_s > 0 and retry_factor > 0
    if retried:
        result = _evaluate_timed(domain, solution, seed, record, retry_factor * timeout_s)
    if result is None:
        limits = f"{timeout_s:g} s" + (f", then {retry_factor * timeout_s:g} s on its retry"
                                       if retried else "")
        result = ScenarioResult.failure(f"timeout: scenario ran past {limits}",
                                        scenario=np.asarray(solution))
    if retried:
        result.info["timeout_retried"] = True
    result.info.setdefault("wall_s", time.perf_counter() - start)
    return result


def evaluate_chunk(
    domain_cfg: dict,
    solutions: np.ndarray,
    seeds: np.ndarray,
    record: bool = False,
    timeout_s: float = 0.0,
    retry_factor: float = 0.0,
) -> list[ScenarioResult]:
    """Evaluates a chunk of solutions with the cached domain of this process."""
    domain = get_domain(domain_cfg)
    return [
        _evaluate_one(domain, sol, seed, record, timeout_s, retry_factor)
        for sol, seed in zip(np.asarray(solutions), np.asarray(seeds))
    ]
