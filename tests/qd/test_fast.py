"""The inner-loop speed-up leaves pyribs' results bit-identical."""

from __future__ import annotations

import numpy as np
from ribs.emitters import EvolutionStrategyEmitter, GradientArborescenceEmitter
from ribs.emitters.opt import _cma_es
from ribs.schedulers import Scheduler

from sasgen.domains.base import ArchiveSpec
from sasgen.qd.archives import make_archive
from sasgen.qd.fast import single_blas_thread

SPEC = ArchiveSpec(dims=(10, 10), ranges=((-1.0, 1.0), (-1.0, 1.0)), learning_rate=0.1,
                   threshold_min=0.0)


def _run(dqd: bool, fast: bool) -> np.ndarray:
    archive = make_archive(SPEC, solution_dim=4, seed=0)
    common = dict(x0=np.zeros(4), sigma0=0.5, ranker="imp", restart_rule="basic", bounds=None,
                  batch_size=8)
    if dqd:
        ems = [GradientArborescenceEmitter(archive, lr=1.0, grad_opt="gradient_ascent",
                                           selection_rule="filter", seed=i, **common)
               for i in range(2)]
    else:
        ems = [EvolutionStrategyEmitter(archive, selection_rule="mu", seed=i, **common)
               for i in range(2)]
    sched = Scheduler(archive, ems, add_mode="batch")

    def f(x):
        return 10 - np.sum(x**2, axis=1), np.tanh(x[:, :2])

    def loop():
        for _ in range(30):
            if dqd:
                x = sched.ask_dqd()
                o, m = f(x)
                jac = np.concatenate([-2 * x[:, None, :], np.eye(4)[None, :2, :].repeat(len(x), 0)], 1)
                sched.tell_dqd(o, m, jac)
            x = sched.ask()
            sched.tell(*f(x))

    if fast:
        with single_blas_thread():
            loop()
    else:
        loop()
    return np.sort(archive.data("objective"))


def test_fast_path_is_bit_identical_and_restores_pyribs():
    cls = _cma_es.CMAEvolutionStrategy
    before = {m: cls.__dict__[m] for m in ("ask", "tell")}
    # pyribs wraps both methods (threadpool_limits); the fast path must find and unwrap them,
    # otherwise the comparison below would compare pyribs with itself.
    assert all(hasattr(fn, "__wrapped__") for fn in before.values())
    with single_blas_thread():
        assert all(cls.__dict__[m] is fn.__wrapped__ for m, fn in before.items())
    for dqd in (False, True):
        np.testing.assert_array_equal(_run(dqd, fast=False), _run(dqd, fast=True))
    assert all(cls.__dict__[m] is fn for m, fn in before.items())
