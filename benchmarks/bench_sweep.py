"""Benchmark detectability sweeps (gearviz.sweep): records/s and noisy feature sets/s in process and on Dask.

Prints, side by side, the median wall time of one sweep in process, on ``LocalCluster(1)`` and on ``LocalCluster(2)``
(Dask overhead = LocalCluster(1) / in process − 1; the speed-up of 2 workers = in process / LocalCluster(2)), the
time per stage of one record (simulation of a new pit, clean signals, noise sums, features) and the size of the
result. Each repeat sweeps new pit radii, so no record is a cache hit.

    python benchmarks/bench_sweep.py              # --small: 24 records x 20 seeds x 5 SNRs (2,400 noisy sets)
    python benchmarks/bench_sweep.py --reference  # 1,000 records x 20 seeds x 5 SNRs (100,000 noisy sets), once,
                                                  # on LocalCluster(2) only (--modes to choose)

Goal on a 2-core machine: >= 40 records/s and >= 2,000 noisy feature sets/s, the reference <= 75 s and <= 200 MB,
Dask overhead <= 10 %, 2 workers >= 1.7x.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from gearviz.cluster import worker_malloc
from gearviz.features import feature_matrix
from gearviz.sweep import Axis, single_pit_scenario, sweep
from gearviz.sweep import run as sweep_run

SNRS = (-10.0, 0.0, 10.0, 20.0, 30.0)


def _clear_process_caches() -> None:
    sweep_run._PIPE = None
    sweep_run._NOISE.clear()
    sweep_run._HEALTHY.clear()


def _axes(records: int, rep: int) -> tuple[Axis, Axis]:
    radii = np.linspace(0.3 + 1e-4 * rep, 1.8, records)       # new radii every repeat: no cached record
    return Axis("radius_mm", tuple(radii)), Axis("snr_db", SNRS)


def _one(mode: str, records: int, seeds: int, rep: int, client) -> tuple[float, float, int]:
    """(wall s, compute s, result bytes) of one sweep; compute = this process's CPU time in process, the workers'
    summed task compute time on Dask (so wall − compute / workers is what the scheduling costs)."""
    sc = single_pit_scenario()
    if mode == "process":
        _clear_process_caches()
        c0, t0 = time.process_time(), time.perf_counter()
        res = sweep(sc, _axes(records, rep), seeds=seeds, condition=1)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    else:
        from dask.distributed import get_task_stream

        client.run(_clear_process_caches)                 # the workers start cold, as the in-process run does
        with get_task_stream(client) as ts:
            t0 = time.perf_counter()
            res = sweep(sc, _axes(records, rep), seeds=seeds, condition=1, scheduler=client.scheduler.address)
            dt = time.perf_counter() - t0
        cpu = sum(s["stop"] - s["start"] for d in ts.data for s in d["startstops"] if s["action"] == "compute")
    assert res.complete
    return dt, cpu, res.nbytes


def _modes(modes: list[str], records: int, seeds: int, repeat: int) -> dict[str, list[tuple[float, float, int]]]:
    """Every mode's runs, the modes interleaved repeat by repeat (a shared machine's load falls on all alike)."""
    from contextlib import ExitStack

    runs: dict[str, list] = {m: [] for m in modes}
    with ExitStack() as stack:
        clients = {}
        for m in modes:
            if m == "process":
                continue
            from dask.distributed import Client, LocalCluster

            stack.enter_context(worker_malloc())
            cluster = stack.enter_context(LocalCluster(n_workers=int(m[-1]), threads_per_worker=1, processes=True,
                                                       dashboard_address=None))
            clients[m] = stack.enter_context(Client(cluster))
            clients[m].run(lambda: __import__("gearviz.sweep.run"))     # workers import gearviz before the clock
        for r in range(repeat):
            for m in modes:
                runs[m].append(_one(m, records, seeds, r * len(modes) + modes.index(m), clients.get(m)))
    return runs


def _stages(repeat: int = 5) -> dict[str, float]:
    """Median ms of each stage of one record with 20 seeds x 5 SNRs, in process (caches cleared between)."""
    from gearviz.scenario import Scenario
    from gearviz.sweep import SweepSpec

    sc = single_pit_scenario()
    out: dict[str, list[float]] = {k: [] for k in ("simulate new pit", "clean signals", "noise sums (100 sets)",
                                                  f"features (100 sets, stacks of {sweep_run.BATCH} + 1)",
                                                  "record_features total")}
    spec = SweepSpec(sc, _axes(repeat, 99), seeds=20, condition=1)
    pts = [p for p in spec.points() if p["snr_db"] == SNRS[0]]
    sweep_run.record_features(sweep_run.record_tasks(spec, pts[:1])[0][0])      # unit noise, healthy: cached
    for p in pts[1:repeat]:
        psc: Scenario = spec.point_scenario(p)
        pipe = sweep_run._pipeline()
        geo, dyn, lay = psc.geometry(), psc.dynamics_params(), psc.conditions[1].layout
        t0 = time.perf_counter()
        rec = pipe.record(geo, lay, dyn)
        t1 = time.perf_counter()
        clean = pipe.signals(geo, lay, dyn)
        t2 = time.perf_counter()
        noises = sweep_run._unit_noises(clean, rec.theta, psc.noise_seeds(), None, 1)
        sets = [s for snr in SNRS for s in sweep_run._noisy(clean, noises, snr, None)]
        t3 = time.perf_counter()
        for k in range(0, len(sets), 20):
            sweep_run._features(sets[0], sets[k:k + 20], clean.fs)
        t4 = time.perf_counter()
        task = sweep_run.record_tasks(spec, [{"radius_mm": p["radius_mm"] + 1e-5, "snr_db": s} for s in SNRS])[0][0]
        sweep_run.record_features(task)
        t5 = time.perf_counter()
        for k, v in zip(out, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
            out[k].append(v * 1e3)
    return {k: statistics.median(v) for k, v in out.items()}


def _batches() -> dict[int, float]:
    """ms per noisy set of feature_matrix called on stacks of 1, 5 and 20 sets (vectorising across seeds)."""
    _clear_process_caches()
    sc = single_pit_scenario()
    spec_sc = sc.replace(snr_db=0.0, seeds=20)
    task = {"scenario": spec_sc.to_json(), "condition": 1, "noise": [[0.0, "each"]]}
    sweep_run.record_features(task)
    pipe = sweep_run._pipeline()
    geo, dyn, lay = spec_sc.geometry(), spec_sc.dynamics_params(), spec_sc.conditions[1].layout
    rec, clean = pipe.record(geo, lay, dyn), pipe.signals(geo, lay, dyn)
    sets = sweep_run._noisy(clean, sweep_run._unit_noises(clean, rec.theta, spec_sc.noise_seeds(), None, 1), 0.0, None)
    out = {}
    for b in (1, 5, 20):
        ts = []
        for _ in range(3):
            t0 = time.perf_counter()
            for k in range(0, 20, b):
                feature_matrix(sets[k:k + b], clean.fs)
            ts.append((time.perf_counter() - t0) / 20 * 1e3)
        out[b] = min(ts)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--small", action="store_true", help="24 records x 20 seeds x 5 SNRs (default)")
    size.add_argument("--reference", action="store_true", help="1,000 records x 20 seeds x 5 SNRs, once")
    ap.add_argument("--repeat", type=int, default=None, help="repeats per mode (default 3 small, 1 reference)")
    ap.add_argument("--modes", default=None, help="comma list of process, lc1, lc2 (default all; reference: lc2)")
    a = ap.parse_args()
    records = 1000 if a.reference else 24
    seeds = 20
    repeat = a.repeat or (1 if a.reference else 3)
    modes = (a.modes or ("lc2" if a.reference else "process,lc1,lc2")).split(",")
    sets = records * seeds * len(SNRS)
    print(f"sweep: {records} records x {seeds} seeds x {len(SNRS)} SNRs = {sets:,} noisy feature sets; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start (shared machine)")
    if not a.reference:
        st = _stages()
        print("stages of one record (20 seeds x 5 SNRs), median ms, in process:")
        for k, v in st.items():
            print(f"  {k:<38} {v:8.1f}")
        b = _batches()
        print("feature_matrix per noisy set, by stack size: "
              + ", ".join(f"{k}: {v:.2f} ms" for k, v in b.items()))
    medians = {}
    for m, runs in _modes(modes, records, seeds, repeat).items():
        ts = [r[0] for r in runs]
        med, cpu = statistics.median(ts), statistics.median(r[1] for r in runs)
        medians[m] = med
        print(f"  {m:<8} median {med:7.2f} s of {len(ts)} ({', '.join(f'{t:.2f}' for t in ts)}): "
              f"{records / med:6.1f} records/s, {sets / med:7.0f} noisy sets/s; compute {cpu:.2f} s "
              f"({records / cpu:.1f} records/s of one core); result {runs[-1][2] / 2**20:.1f} MB")
    if "process" in medians and "lc1" in medians:
        print(f"  Dask overhead, LocalCluster(1) / in process - 1: {medians['lc1'] / medians['process'] - 1:+.1%} "
              "(target <= 10 %)")
    if "process" in medians and "lc2" in medians:
        print(f"  2 workers, in process / LocalCluster(2): {medians['process'] / medians['lc2']:.2f}x (target >= 1.7x)")
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"load average {os.getloadavg()[0]:.1f} at the end; this process's peak RSS {rss:.0f} MB")


if __name__ == "__main__":
    main()
