"""Where long work runs: in this process, on a Dask ``LocalCluster``, or on a running Dask scheduler.

``scheduler`` everywhere (``gearviz reproduce --scheduler``, :mod:`gearviz.studies`, the dashboard's studies) is
``None`` (in process), ``"local"`` (a ``LocalCluster`` of this machine's cores) or the address of a running
``dask.distributed`` scheduler (``tcp://host:8786``). A shared server reads it from the environment variable
``GEARVIZ_DASK_SCHEDULER`` (docs/deploy.md). An address is checked before any work starts, and a scheduler that
does not answer within :data:`CONNECT_TIMEOUT_S` is an :class:`~gearviz.errors.InputError`, not a hang.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from .errors import InputError, excerpt

__all__ = ["CONNECT_TIMEOUT_S", "check_scheduler", "env_scheduler", "dask_client", "worker_malloc"]

#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT_S = 8
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ucx|inproc|ws|wss)://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$|^inproc://\S+$")


def check_scheduler(scheduler: Any) -> str | None:
    """``None``, ``"local"`` or a scheduler address (``[tcp://]host:port``), else :class:`InputError`."""
    if scheduler is None or scheduler == "local":
        return scheduler
    if not isinstance(scheduler, str) or len(scheduler) > 200 or not _ADDRESS.match(scheduler.strip()):
        raise InputError("scheduler", f"must be 'local' or a Dask scheduler address like tcp://host:8786, "
                                      f"got {excerpt(scheduler)}")
    return scheduler.strip()


def env_scheduler() -> str | None:
    """The scheduler named by ``GEARVIZ_DASK_SCHEDULER`` (unset or empty: ``None``, work stays in process)."""
    return check_scheduler(os.environ.get("GEARVIZ_DASK_SCHEDULER", "").strip() or None)


def worker_malloc() -> Any:
    """A Dask config context in which the worker processes a ``LocalCluster`` spawns keep glibc's adaptive
    allocator: Dask sets ``MALLOC_TRIM_THRESHOLD_=65536`` for its workers by default, which also switches off
    glibc's dynamic mmap threshold, so every feature stack of a few MB is mapped and unmapped anew — measured
    about twice the time per sweep task (benchmarks/bench_sweep.py; docs/deploy.md for workers started by hand)."""
    import dask

    return dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None})


@contextmanager
def dask_client(scheduler: str) -> Iterator[Any]:
    """A ``dask.distributed.Client`` for ``scheduler`` (``"local"``: a ``LocalCluster`` closed afterwards)."""
    scheduler = check_scheduler(scheduler)
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - depends on the optional extra
        raise InputError("scheduler", "Dask is not installed: pip install 'gearviz[dask]'") from None
    if scheduler == "local":
        with worker_malloc(), LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           dashboard_address=None) as cluster, Client(cluster) as client:
            yield client
        return
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError) as e:
        raise InputError("scheduler", f"no Dask scheduler answered at {scheduler} within {CONNECT_TIMEOUT_S} s "
                                      f"({type(e).__name__})") from None
    with client:
        yield client
