"""Faults injected into evaluation processes (local child processes, Dask workers).

Functions here are importable by reference in a spawned child (``tests/`` is on ``sys.path``),
so they can be passed as ``LocalEvaluator(initializer=...)`` or to
``Client.register_worker_callbacks``.
"""

from __future__ import annotations

import os
import signal
import time


def poison_teleop(action: str, x0: float, width: float = 0.0) -> None:
    """Makes every teleop scenario whose first parameter (goal 1's x) lies in
    ``[x0, x0 + width]`` ``segfault`` or ``hang``."""
    from sasgen.domains.teleop import TeleopDomain

    if getattr(TeleopDomain, "_poisoned", False):
        return
    original = TeleopDomain.simulate

    def simulate(self, solution, *, seed, record=False):
        if x0 - 1e-9 <= solution[0] <= x0 + width + 1e-9:
            if action == "segfault":
                os.kill(os.getpid(), signal.SIGSEGV)
            elif action == "hang":
                time.sleep(60)
        return original(self, solution, seed=seed, record=record)

    TeleopDomain.simulate, TeleopDomain._poisoned = simulate, True
