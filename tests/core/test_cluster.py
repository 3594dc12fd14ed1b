"""The Dask path past one machine: studies on a given scheduler, one task per scenario shared by every
server process, a worker killed mid-study retried, an unreachable or stuck cluster a clear message."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from gearviz.cluster import check_scheduler, env_scheduler
from gearviz.errors import InputError
from gearviz.pipeline import Pipeline
from gearviz.scenario import Scenario
from gearviz.studies import run_rankings

distributed = pytest.importorskip("dask.distributed")


def _wait_until(fn, timeout: float, what: str):
    """Poll ``fn()`` until it returns a truthy value (returned); fail after ``timeout`` seconds naming ``what``."""
    end = time.monotonic() + timeout
    while not (v := fn()):
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.05)
    return v


def _count_task_runs(dask_scheduler=None):
    return sum(1 for ts in dask_scheduler.tasks.values() if ts.key.startswith("gearviz-ranking-"))


def _processing_workers(dask_scheduler=None):
    """The addresses of the workers computing one of the study's tasks now."""
    return sorted({ts.processing_on.address for ts in dask_scheduler.tasks.values()
                   if ts.key.startswith("gearviz-ranking-") and ts.processing_on is not None})


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


def _scenarios(n: int = 4, seeds: int = 3) -> list[Scenario]:
    return [Scenario(snr_db=float(s), seeds=seeds) for s in range(n)]


def test_rankings_on_a_given_scheduler_equal_the_in_process_ones(cluster):
    scs = _scenarios(3, 1)
    local = run_rankings(scs, pipeline=Pipeline())
    remote = run_rankings(scs, scheduler=cluster.scheduler_address)
    for a, b in zip(local, remote, strict=True):
        assert [r.feature for r in a[:10]] == [r.feature for r in b[:10]]
        assert a[0].pcc == pytest.approx(b[0].pcc, abs=1e-12)


def test_two_server_processes_asking_for_the_same_study_share_one_task_per_scenario(cluster):
    scs = _scenarios(4, 4)
    out: dict[str, list] = {}

    def ask(name: str) -> None:
        out[name] = run_rankings(scs, scheduler=cluster.scheduler_address)

    seen = []
    with distributed.Client(cluster.scheduler_address) as watcher:
        threads = [threading.Thread(target=ask, args=(n,)) for n in ("a", "b")]
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):   # sampled while the two ask (the count of the scheduler's tasks)
            seen.append(watcher.run_on_scheduler(_count_task_runs))
            time.sleep(0.05)
        for t in threads:
            t.join()
    assert max(seen) <= len(scs)                      # never two tasks for one scenario
    assert [r[0].feature for r in out["a"]] == [r[0].feature for r in out["b"]]


def test_a_worker_killed_mid_study_is_retried_on_another(cluster):
    scs = _scenarios(6, 6)
    result: dict[str, object] = {}

    def ask() -> None:
        try:
            result["ok"] = run_rankings(scs, scheduler=cluster.scheduler_address)
        except Exception as e:  # noqa: BLE001
            result["error"] = e

    t = threading.Thread(target=ask)
    t.start()
    with distributed.Client(cluster.scheduler_address) as c:
        busy = _wait_until(lambda: c.run_on_scheduler(_processing_workers), 120, "a worker computing the study")
        pids = c.run(os.getpid, workers=busy[:1])
    os.kill(next(iter(pids.values())), signal.SIGKILL)   # mid-study: that worker holds one of its tasks
    t.join(240)
    assert not t.is_alive()
    assert "ok" in result, result.get("error")
    assert len(result["ok"]) == len(scs) and all(r for r in result["ok"])


def test_scheduler_from_the_environment(monkeypatch):
    monkeypatch.setenv("GEARVIZ_DASK_SCHEDULER", "tcp://10.0.0.5:8786")
    assert env_scheduler() == "tcp://10.0.0.5:8786"
    monkeypatch.setenv("GEARVIZ_DASK_SCHEDULER", "")
    assert env_scheduler() is None
    monkeypatch.setenv("GEARVIZ_DASK_SCHEDULER", "not a scheduler")
    with pytest.raises(InputError) as e:
        env_scheduler()
    assert e.value.field == "scheduler"


@pytest.mark.timeout(10)
@pytest.mark.parametrize("bad", ["bogus", "tcp://", "http://x", 5, "a b:1"])
def test_bad_scheduler_names_are_refused_at_once(bad):
    """Refused before any connection is tried (how fast: ``benchmarks/bench_refusals.py``)."""
    with pytest.raises(InputError):
        check_scheduler(bad)


def test_dashboard_studies_run_on_the_cluster_named_by_the_environment(cluster, monkeypatch):
    from gearviz.ui.session.state import SessionState

    monkeypatch.setenv("GEARVIZ_DASK_SCHEDULER", cluster.scheduler_address)
    calls = []
    import gearviz.studies as studies

    real = studies.run_rankings
    def spy(scs, pipeline=None, scheduler=None, progress=None):
        calls.append(scheduler)
        return real(scs, pipeline, scheduler, progress)
    monkeypatch.setattr(studies, "run_rankings", spy)
    state = SessionState(pipeline=Pipeline(), scenario=Scenario(seeds=1))
    state.run_studies()
    assert state.damping is not None and state.noise is not None
    assert calls and all(c == cluster.scheduler_address for c in calls)
