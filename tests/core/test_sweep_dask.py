"""Sweeps on Dask: the same numbers as in process, one content-keyed task per record shared by two sessions,
cancel stops the pending tasks."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from gearviz.sweep import Axis, single_pit_scenario, sweep
from gearviz.sweep.run import record_tasks, task_key

distributed = pytest.importorskip("dask.distributed")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        yield c


def _scenario():
    return single_pit_scenario().replace(dynamics={"n_rev": 2})


AXES = (Axis("radius_mm", (0.5, 1.0, 1.5)), Axis("snr_db", (0.0, 20.0)))


def test_a_sweep_on_dask_gives_the_in_process_numbers(cluster):
    local = sweep(_scenario(), AXES, seeds=3, condition=1)
    remote = sweep(_scenario(), AXES, seeds=3, condition=1, scheduler=cluster.scheduler_address)
    assert remote.complete and remote.points == local.points
    np.testing.assert_allclose(remote.damaged, local.damaged, rtol=1e-12, atol=0)
    np.testing.assert_allclose(remote.healthy, local.healthy, rtol=1e-12, atol=0)
    np.testing.assert_allclose(remote.pod, local.pod, equal_nan=True)


def _sweep_tasks(dask_scheduler=None):
    return sum(1 for ts in dask_scheduler.tasks.values() if str(ts.key).startswith("gearviz-sweep-"))


def test_two_sessions_asking_for_the_same_sweep_share_one_task_per_record(cluster):
    sc = _scenario().replace(seed=7)                   # not computed by the other tests
    axes = (Axis("radius_mm", (0.6, 0.9, 1.2, 1.4)), Axis("snr_db", (5.0,)))
    spec_tasks = record_tasks(*_spec_points(sc, axes))[0]
    assert len({task_key(t) for t in spec_tasks}) == 4
    out, seen = {}, []

    def ask(name):
        out[name] = sweep(sc, axes, seeds=3, condition=1, scheduler=cluster.scheduler_address)

    with distributed.Client(cluster.scheduler_address) as watcher:
        threads = [threading.Thread(target=ask, args=(n,)) for n in "ab"]
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            seen.append(watcher.run_on_scheduler(_sweep_tasks))
            time.sleep(0.05)
        for t in threads:
            t.join()
    assert max(seen) <= 4
    np.testing.assert_array_equal(out["a"].damaged, out["b"].damaged)


def _spec_points(sc, axes):
    from gearviz.sweep import SweepSpec

    spec = SweepSpec(sc, axes, seeds=3, condition=1)
    return spec, spec.points()


def test_cancel_on_dask_stops_the_pending_tasks(cluster):
    stop = threading.Event()
    axes = (Axis("radius_mm", tuple(np.linspace(0.3, 1.6, 8))), Axis("snr_db", (3.0,)))
    res = sweep(_scenario().replace(seed=11), axes, seeds=3, condition=1, scheduler=cluster.scheduler_address,
                progress=lambda done, total, partial: stop.set(), cancel=stop)
    assert res.cancelled and 1 <= int(res.done.sum()) < len(res.points)
    assert np.isnan(res.damaged[~res.done]).all()


def _processing_workers(dask_scheduler=None):
    return sorted({ts.processing_on.address for ts in dask_scheduler.tasks.values()
                   if str(ts.key).startswith("gearviz-sweep-") and ts.processing_on is not None})


def test_a_worker_killed_mid_sweep_has_its_task_retried():
    import os
    import signal

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        axes = (Axis("radius_mm", tuple(np.linspace(0.3, 1.6, 8))), Axis("snr_db", (0.0, 10.0)))
        out: dict = {}

        def ask():
            try:
                out["ok"] = sweep(_scenario().replace(seed=13), axes, seeds=4, condition=1,
                                  scheduler=c.scheduler_address)
            except Exception as e:  # noqa: BLE001
                out["error"] = e

        t = threading.Thread(target=ask)
        t.start()
        with distributed.Client(c.scheduler_address) as watcher:
            end = time.monotonic() + 120
            while not (busy := watcher.run_on_scheduler(_processing_workers)) and time.monotonic() < end:
                time.sleep(0.05)
            assert busy, "no worker started a sweep task"
            pid = next(iter(watcher.run(os.getpid, workers=busy[:1]).values()))
        os.kill(pid, signal.SIGKILL)                 # it holds one of the sweep's tasks
        t.join(240)
        assert not t.is_alive() and "ok" in out, out.get("error")
        assert out["ok"].complete and np.isfinite(out["ok"].damaged).all()
