"""Serial vs Dask evaluation, timeouts and crashes as counted failures."""

from __future__ import annotations

import functools
import time

import numpy as np
import pandas as pd
import pytest
from fault_injection import poison_teleop
from support import compose_config

from sasgen.eval import LocalEvaluator
from sasgen.eval.dask import DaskEvaluator
from sasgen.run import run


def _frame(archive):
    return pd.DataFrame(archive.data(return_type="pandas")).sort_values("index").reset_index(drop=True)


def _hang(self, solution, *, seed, record=False):
    time.sleep(30)


@pytest.fixture(scope="module")
def teleop_cfg():
    return compose_config(["domain=teleop"]).domain


def test_serial_timeout_is_a_failure(teleop_cfg, monkeypatch):
    from sasgen.domains.teleop import TeleopDomain

    monkeypatch.setattr(TeleopDomain, "simulate", _hang)
    ev = LocalEvaluator(domain_cfg=teleop_cfg, timeout_s=0.3, isolation="none")
    t0 = time.perf_counter()
    results = ev.evaluate(np.tile(np.array([0.6, 0.05, 0.55, 0.0, 0, 0, 0, 0, 0]), (2, 1)),
                          np.array([1, 2]))
    assert time.perf_counter() - t0 < 5
    assert [r.ok for r in results] == [False, False]
    assert all(r.reason.startswith("timeout") for r in results)


SCENARIO = np.array([0.6, 0.05, 0.55, 0.0, 0, 0, 0, 0, 0])


def test_a_scenario_past_the_limit_gets_one_retry_with_a_longer_one(teleop_cfg, monkeypatch):
    """timeout_retry_factor=10: a scenario slowed past 0.3 s once (as by other load) is
    retried under 3 s and gives the outcome of an unhurried evaluation; without the retry it
    is a timeout."""
    from sasgen.domains.teleop import TeleopDomain

    plain = LocalEvaluator(domain_cfg=teleop_cfg, isolation="none").evaluate(
        SCENARIO[None], np.array([1]))[0]
    original, calls = TeleopDomain.simulate, []

    def slow_once(self, solution, *, seed, record=False):
        calls.append(seed)
        if len(calls) == 1:
            time.sleep(2)
        return original(self, solution, seed=seed, record=record)

    monkeypatch.setattr(TeleopDomain, "simulate", slow_once)
    ev = LocalEvaluator(domain_cfg=teleop_cfg, timeout_s=0.3, timeout_retry_factor=10,
                         isolation="none")
    got = ev.evaluate(SCENARIO[None], np.array([1]))[0]
    assert got.ok and got.info["timeout_retried"] and len(calls) == 2
    assert (got.objective, list(got.measures)) == (plain.objective, list(plain.measures))
    calls.clear()
    ev = LocalEvaluator(domain_cfg=teleop_cfg, timeout_s=0.3, timeout_retry_factor=0,
                         isolation="none")
    got = ev.evaluate(SCENARIO[None], np.array([1]))[0]
    assert not got.ok and got.reason == "timeout: scenario ran past 0.3 s" and len(calls) == 1


def test_warm_up_runs_once_per_process_outside_the_limit(teleop_cfg, monkeypatch):
    """A warm-up longer than the scenario limit (a JIT compile, say) fails no scenario and
    runs once for the process's domain, not once per scenario."""
    from sasgen.domains.teleop import TeleopDomain
    from sasgen.eval import worker

    warmed = []
    monkeypatch.setattr(worker, "_DOMAINS", {})
    monkeypatch.setattr(TeleopDomain, "warm_up", lambda self: (warmed.append(1),
                                                               time.sleep(2.5)))
    # a limit far above a scenario's time (12 ms quiet, 0.3 s seen under load 10), below the
    # warm-up's
    ev = LocalEvaluator(domain_cfg=teleop_cfg, timeout_s=2.0, timeout_retry_factor=0,
                         isolation="none")
    first = ev.evaluate(SCENARIO[None], np.array([1]))[0]
    second = ev.evaluate(SCENARIO[None], np.array([2]))[0]
    assert first.ok and second.ok and "timeout_retried" not in first.info
    assert warmed == [1]


def test_a_failing_warm_up_names_the_domain(teleop_cfg, monkeypatch):
    from sasgen.domains.teleop import TeleopDomain
    from sasgen.eval import worker

    def broken(self):
        raise OSError("no licence")

    monkeypatch.setattr(worker, "_DOMAINS", {})
    monkeypatch.setattr(TeleopDomain, "warm_up", broken)
    ev = LocalEvaluator(domain_cfg=teleop_cfg, isolation="none")
    with pytest.raises(RuntimeError, match=r"teleop: warm_up\(\) failed: OSError\('no licence'\)"):
        ev.evaluate(SCENARIO[None], np.array([1]))


def test_wrong_size_solution_is_a_clear_error(teleop_cfg):
    ev = LocalEvaluator(domain_cfg=teleop_cfg)
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        ev.evaluate(np.zeros((1, 7)), np.array([0]))
    res = ev.evaluate(np.full((1, 9), np.nan), np.array([0]))
    assert not res[0].ok and "non-finite" in res[0].reason


def _cached_domains() -> int:
    from sasgen.eval import worker

    return len(worker._DOMAINS)


def _profiler_enabled() -> bool:
    import dask

    return bool(dask.config.get("distributed.worker.profile.enabled"))


def test_dask_matches_local_and_survives_faults(tmp_path):
    """eval=dask (2-worker LocalCluster) gives the same final archive as eval=local."""
    common = ["algo=cma_mae", "domain=teleop", "budget=60", "seed=4", "progress=false",
              "tracking.enabled=false"]
    local = run(compose_config(common + ["eval=local"]), output_dir=tmp_path / "local")
    dask = run(compose_config(common + ["eval=dask", "eval.n_workers=2", "eval.chunk_size=3"]),
               output_dir=tmp_path / "dask")
    pd.testing.assert_frame_equal(_frame(local.algorithm.final_archive),
                                  _frame(dask.algorithm.final_archive))

    cfg = compose_config(["domain=teleop"]).domain
    with DaskEvaluator(domain_cfg=cfg, n_workers=2, chunk_size=2, timeout_s=4.0) as ev:
        sols = np.tile(np.array([0.6, 0.05, 0.55, 0.0, 0, 0, 0, 0, 0]), (4, 1))
        serial = LocalEvaluator(domain_cfg=cfg).evaluate(sols, np.arange(4))
        seen: list[int] = []
        ev.progress = seen.append  # the run's progress bar: called as each chunk completes
        results = ev.evaluate(sols, np.arange(4))
        assert [r.objective for r in results] == [r.objective for r in serial]
        deadline = time.time() + 10  # Dask calls back from its own thread
        while sum(seen) < 4 and time.time() < deadline:
            time.sleep(0.05)
        assert seen == [2, 2]
        ev.progress = None
        # warm_up reaches every worker (evaluate's chunks may all land on one of them)
        assert ev.warm_up(sols[:1], np.arange(1)) == 2
        cached = ev.client.run(_cached_domains)
        assert sorted(cached.values()) == [1, 1]
        # no dashboard: the workers' statistical profiler is off (it costs evaluation time)
        assert set(ev.client.run(_profiler_enabled).values()) == {False}

        def patch_hang():
            from sasgen.domains.teleop import TeleopDomain

            TeleopDomain.simulate = _hang

        ev.client.run(patch_hang)
        t0 = time.perf_counter()
        hung = ev.evaluate(sols, np.arange(4))
        assert time.perf_counter() - t0 < 40
        assert all(not r.ok and r.reason.startswith("timeout") for r in hung)
        # the hung workers were restarted: fresh processes evaluate normally again
        deadline = time.time() + 30
        while ev.n_workers < 2 and time.time() < deadline:
            time.sleep(0.2)
        ev.warm_up(sols[:1], np.arange(1))  # the fresh workers build their domains first
        again = ev.evaluate(sols, np.arange(4))
        assert [r.objective for r in again] == [r.objective for r in serial], [
            r.reason for r in again]


def test_dask_segfault_fails_only_its_own_scenario():
    """One scenario that segfaults every worker it runs on (KilledWorker) fails alone: the
    other scenarios of its chunk are re-run one by one and keep their true results.

    Each crash restarts a worker, and a re-run on a fresh worker pays its start-up (imports,
    PyBullet world); on a loaded machine that takes many times its quiet few seconds. The
    scenario time limit (a guard here: nothing should time out) is therefore scaled by what
    a fresh process takes on this machine now (:func:`_fresh_process_s`).
    """
    cfg = compose_config(["domain=teleop"]).domain
    sols = _six_scenarios()
    serial = LocalEvaluator(domain_cfg=cfg, isolation="none").evaluate(sols, np.arange(6))
    timeout_s = max(20.0, 5 * _fresh_process_s(cfg, sols[:1]))
    with DaskEvaluator(domain_cfg=cfg, n_workers=2, chunk_size=3, timeout_s=timeout_s) as ev:
        # on every worker, also the ones started after a crash
        ev.client.register_worker_callbacks(functools.partial(poison_teleop, "segfault", 0.6123))
        results = ev.evaluate(sols, np.arange(6))
    assert [r.ok for r in results] == [True, True, False, True, True, True], [r.reason for r in results]
    assert "worker error" in results[2].reason
    for i in (0, 1, 3, 4, 5):
        assert results[i].objective == serial[i].objective


def _fresh_process_s(domain_cfg, solutions) -> float:
    """Seconds a fresh evaluation process takes to start and evaluate ``solutions`` on this
    machine now (spawn, imports, domain): the calibration of the load-dependent limits."""
    t0 = time.perf_counter()
    with LocalEvaluator(domain_cfg=domain_cfg, isolation="process") as ev:
        assert all(r.ok for r in ev.evaluate(solutions, np.arange(len(solutions))))
    return time.perf_counter() - t0


def _six_scenarios():
    rng = np.random.default_rng(0)
    sols = np.column_stack([rng.uniform(0.53, 0.67, 6), rng.uniform(-0.07, 0.17, 6),
                            rng.uniform(0.53, 0.67, 6), rng.uniform(-0.07, 0.17, 6),
                            np.zeros((6, 5))])
    sols[2, 0] = 0.6123  # the poisoned scenario
    return sols


@pytest.mark.parametrize("workers", [1, 2])
def test_local_segfault_fails_only_its_own_scenario(teleop_cfg, workers):
    """eval=local (isolation=process): a scenario that segfaults the simulator process is a
    counted failure; the other scenarios of its batch keep their true results (with several
    child processes too: every unfinished chunk is re-run), and the evaluator goes on
    evaluating in a fresh process."""
    sols = _six_scenarios()
    inproc = LocalEvaluator(domain_cfg=teleop_cfg, isolation="none").evaluate(sols, np.arange(6))
    with LocalEvaluator(domain_cfg=teleop_cfg, isolation="process", chunk_size=2,
                         workers=workers,
                         initializer=functools.partial(poison_teleop, "segfault", 0.6123)) as ev:
        results = ev.evaluate(sols, np.arange(6))
        assert [r.ok for r in results] == [True, True, False, True, True, True], [
            r.reason for r in results]
        assert results[2].reason.startswith("crash") and ev.crashes == 1
        for i in (0, 1, 3, 4, 5):
            assert results[i].objective == inproc[i].objective
            assert np.array_equal(results[i].measures, inproc[i].measures)
        healthy = np.delete(sols, 2, axis=0)
        again = ev.evaluate(healthy, np.arange(5))
        assert [r.objective for r in again] == [r.objective for r in
                                                LocalEvaluator(domain_cfg=teleop_cfg,
                                                               isolation="none").evaluate(
                                                    healthy, np.arange(5))]
        assert ev.crashes == 1


def test_local_workers_give_the_same_archive(tmp_path):
    """``eval=local`` with 2 child processes (a job alone uses the machine) evaluates the same
    scenarios to the same results: the same final archive as 1 child, and progress is reported
    once per chunk."""
    common = ["algo=cma_mae", "domain=teleop", "budget=60", "seed=4", "progress=false",
              "tracking.enabled=false", "eval.chunk_size=5"]
    one = run(compose_config(common + ["eval.n_workers=1"]), output_dir=tmp_path / "one")
    two = run(compose_config(common + ["eval.n_workers=2"]), output_dir=tmp_path / "two")
    pd.testing.assert_frame_equal(_frame(one.algorithm.final_archive),
                                  _frame(two.algorithm.final_archive))
    cfg = compose_config(["domain=teleop"]).domain
    sols = _six_scenarios()
    with LocalEvaluator(domain_cfg=cfg, chunk_size=2, workers=2) as ev:
        seen: list[int] = []
        ev.progress = seen.append
        results = ev.evaluate(sols, np.arange(6))
    assert seen == [2, 2, 2]
    inproc = LocalEvaluator(domain_cfg=cfg, isolation="none").evaluate(sols, np.arange(6))
    assert [r.objective for r in results] == [r.objective for r in inproc]


def test_local_process_timeout_is_a_failure(teleop_cfg):
    """The per-scenario limit also holds in the child process; the batch's others are kept."""
    sols = _six_scenarios()[:4]
    with LocalEvaluator(domain_cfg=teleop_cfg, timeout_s=0.5,
                         initializer=functools.partial(poison_teleop, "hang", 0.6123)) as ev:
        t0 = time.perf_counter()
        results = ev.evaluate(sols, np.arange(4))
    assert time.perf_counter() - t0 < 30
    assert [r.ok for r in results] == [True, True, False, True]
    assert results[2].reason.startswith("timeout") and ev.crashes == 0


def test_local_segfault_in_a_run_is_counted(tmp_path, monkeypatch):
    """A whole run on eval=local survives segfaulting scenarios: each is counted in
    failures.csv and kept out of the archive, and the run finishes its budget."""
    import sasgen.eval.local as L

    original = L.LocalEvaluator.__init__
    band = (0.60, 0.015)  # goal-1 x in [0.600, 0.615]: 3 of the 30 scenarios of seed 3

    def init(self, **kw):
        kw.setdefault("initializer", functools.partial(poison_teleop, "segfault", *band))
        original(self, **kw)

    monkeypatch.setattr(L.LocalEvaluator, "__init__", init)
    cfg = compose_config(["algo=random", "budget=30", "algo.batch_size=10", "seed=3",
                          "progress=false", "tracking.enabled=false"])
    result = run(cfg, output_dir=tmp_path / "run")
    a = result.algorithm
    failures = pd.read_csv(result.output_dir / "failures.csv")
    assert a.evals == 30 and a.failed == len(failures) == 3
    assert failures["reason"].str.startswith("crash").all()
    x = a.final_archive.data("solution")[:, 0]
    assert len(x) > 0 and not np.any((x >= band[0]) & (x <= band[0] + band[1]))


def _listening(pids):
    import psutil

    out = []
    for pid in pids:
        try:
            conns = psutil.Process(pid).net_connections(kind="inet")
        except psutil.Error:
            continue
        out += [c.laddr.ip for c in conns if c.status == psutil.CONN_LISTEN]
    return out


def test_local_cluster_listens_on_loopback_only():
    """The LocalCluster's scheduler and workers bind 127.0.0.1 unless eval.host says else."""
    import os

    import psutil

    cfg = compose_config(["domain=teleop"]).domain
    before = set(_listening([os.getpid()]))
    with DaskEvaluator(domain_cfg=cfg, n_workers=1, chunk_size=2) as ev:
        assert ev.client.scheduler.address.startswith("tcp://127.0.0.1:")
        me = psutil.Process(os.getpid())
        pids = [os.getpid()] + [c.pid for c in me.children(recursive=True)]
        ips = [ip for ip in _listening(pids)]
        new = [ip for ip in ips if ip not in before] or ips
        assert new and all(ip == "127.0.0.1" for ip in new), ips
