"""Running a sweep: one task per simulated record, in process or on Dask (docs/explore.md).

A task (:func:`record_features`) simulates the damaged condition of one record group (every point that differs
only in the noise fields), takes the healthy record of the same pair and dynamics (cached: one simulation per
worker for all the pit sizes), and adds every noise level and seed to the two clean signal sets
(:func:`gearviz.signals.with_noise`, the same sum :class:`~gearviz.pipeline.Pipeline` does). Each seed's unit noise
is computed once per record grid and worker, not once per record: it depends on the pinion angles only.

The features of all seeds of one noise level are one :func:`gearviz.features.feature_matrix` call (the healthy
first seed leading, as the reference of the starred gear metrics). The starred metrics of seed ``s`` refer to the
healthy record *of that seed*, as in :meth:`Pipeline.run`; they are rescaled from the first seed's reference by the
exact identity ``m_p(x)/m_2(h_s)^{p/2} = [m_p(x)/m_2(h_1)^{p/2}] · [m_p(h_s)/m_2(h_s)^{p/2}] / [m_p(h_s)/m_2(h_1)^{p/2}]``
(the last two factors: the healthy seed's own unstarred and its first-seed-referred starred metric).

On Dask each task's key is the hash of its content (the point's scenario JSON, noise levels and seeds), so two
sessions asking for the same record share one task; ``retries=2`` re-runs a task whose worker was lost.
"""

from __future__ import annotations

import hashlib
import json
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..cache import BoundedCache
from ..cluster import check_scheduler, dask_client
from ..errors import InputError
from ..features import FEATURE_NAMES, feature_matrix
from ..pipeline import Pipeline
from ..pitting import pitted_area_fraction
from ..scenario import NOISE_REFERENCES, Scenario
from ..signals import SIGNAL_KEYS, SignalSet, UnitNoise, _noise_sigma, noise_reference_var, unit_noise
from .axes import Axis
from .results import SweepResult
from .spec import DEFAULT_BUDGET, SweepBudget, SweepSpec

__all__ = ["sweep", "run_spec", "record_features", "record_tasks", "task_key", "SWEEP_STALL_S"]

Progress = Callable[[int, int, SweepResult], None]

#: Seconds a Dask sweep may go without a finished task before it is given up (no workers?).
SWEEP_STALL_S = 300
_POLL_S = 0.02
_STAR = tuple((FEATURE_NAMES.index(s), FEATURE_NAMES.index(u)) for s, u in (
    ("RES-F28", "RES-F27"), ("DIFF-F30", "DIFF-F29"), ("DIFF-F32", "DIFF-F31"), ("DIFF-F34", "DIFF-F33"),
    ("FSB-F36", "FSB-F35")))
_STARRED = np.array([s for s, _ in _STAR])
_UNSTARRED = np.array([u for _, u in _STAR])

#: Noisy sets per :func:`~gearviz.features.feature_matrix` call, besides the reference leading each (measured on the
#: shared 2-core machine, a record of 100 sets: median ≈ 370 ms in stacks of 10, ≈ 450 ms in stacks of 5 (the
#: reference costs more), ≈ 730 ms in stacks of 20 (their work arrays leave the caches)).
BATCH = 10

_PIPE: Pipeline | None = None
_NOISE = BoundedCache(max_entries=256, max_bytes=128 * 2**20, name="sweep unit noise")
_HEALTHY = BoundedCache(max_entries=64, max_bytes=128 * 2**20, name="sweep healthy sets and features")


def _pipeline() -> Pipeline:
    """This process's sweep pipeline (apart from the dashboard's shared one: a sweep's records would evict it)."""
    global _PIPE
    if _PIPE is None:
        _PIPE = Pipeline(max_bytes=256 * 2**20)
    return _PIPE


# --------------------------------------------------------------------------------------------------
# one task: a record with all its noise levels and seeds
# --------------------------------------------------------------------------------------------------
def _unit_noises(sig: SignalSet, theta: np.ndarray, seeds: Sequence[int], nh: int | None, sb: int) -> list[UnitNoise]:
    grid = hashlib.blake2b(np.ascontiguousarray(theta).tobytes(), digest_size=16).hexdigest()
    return [_NOISE.get_or_compute((grid, sig.n_rev, sig.Z1, s, nh, sb),
                                  lambda s=s: unit_noise(theta, sig.n_rev, sig.Z1, s, nh, sb)) for s in seeds]


def _noisy(clean: SignalSet, noises: Sequence[UnitNoise], snr: float, ref_var: float | None) -> list[dict]:
    """The four analysed signals of ``clean`` plus each seed's noise at ``snr``: the sum
    :func:`~gearviz.signals.with_noise` forms (same σ, same expression ``clean + σ·noise``, so the same bits),
    for RAW/RES/DIFF/FSB only and with σ computed once for all seeds."""
    sigma = _noise_sigma(float(np.var(clean.y_time)) if ref_var is None else ref_var, snr)
    c = clean.decomposition
    return [{k: getattr(c, k) + sigma * getattr(u.decomposition, k) for k in SIGNAL_KEYS} for u in noises]


def _features(reference: dict, sets: list[dict], fs: float) -> np.ndarray:
    """``(114, len(sets))``: the features of ``sets``, starred metrics referred to ``reference``, in batches of
    :data:`BATCH` (a larger stack runs slower per set: it leaves the caches), each led by ``reference``."""
    return np.concatenate([feature_matrix([reference] + sets[k:k + BATCH], fs)[:, 1:]
                           for k in range(0, len(sets), BATCH)], axis=1)


def record_features(task: dict[str, Any]) -> dict[str, np.ndarray]:
    """Features of the healthy and the damaged condition of one record at every noise level and seed.

    ``task``: ``{"scenario": JSON, "condition": i, "noise": [[snr_db, noise_reference], …]}`` (the scenario
    carries the seeds). Returns ``{"healthy": (K, S, 114), "damaged": (K, S, 114)}`` for the ``K`` noise levels
    and ``S`` seeds, each column as :meth:`Pipeline.run` gives it for that condition, level and seed.
    """
    sc = Scenario.from_json(task["scenario"])
    i = int(task["condition"])
    pipe = _pipeline()
    geo, dyn, nh, sb = sc.geometry(), sc.dynamics_params(), sc.n_harmonics, sc.sideband_orders
    lay_h, lay_d = sc.conditions[0].layout, sc.conditions[i].layout
    rec_h = pipe.record(geo, lay_h, dyn)
    clean_h = pipe.signals(geo, lay_h, dyn, None, None, nh, sb)
    clean_d = pipe.signals(geo, lay_d, dyn, None, None, nh, sb)
    seeds = sc.noise_seeds()
    noises = _unit_noises(clean_h, rec_h.theta, seeds, nh, sb)
    # the damaged record's own angles (the same grid, so the same cached noise, unless the solver's θ differs)
    noises_d = _unit_noises(clean_d, pipe.record(geo, lay_d, dyn).theta, seeds, nh, sb)
    ref_var = noise_reference_var(rec_h.y1)
    fs = clean_h.fs
    out_h, out_d = [], []
    for snr, ref in task["noise"]:
        rv = ref_var if ref == "reference" else None
        sets_h = _HEALTHY.get_or_compute(("sets", geo, lay_h, dyn, snr, rv, seeds, nh, sb),
                                         lambda snr=snr, rv=rv: _noisy(clean_h, noises, snr, rv))
        # the healthy seeds referred to the first one (cached: every record of this pair shares them)
        raw_h = _HEALTHY.get_or_compute(("features", geo, lay_h, dyn, snr, rv, seeds, nh, sb),
                                        lambda sets_h=sets_h: _features(sets_h[0], sets_h, fs))
        raw_d = _features(sets_h[0], _noisy(clean_d, noises_d, snr, rv), fs)
        with np.errstate(all="ignore"):
            raw_d[_STARRED, 1:] *= raw_h[_UNSTARRED, 1:] / raw_h[_STARRED, 1:]
        own_h = raw_h.copy()
        own_h[_STARRED] = raw_h[_UNSTARRED]
        out_h.append(own_h.T)
        out_d.append(raw_d.T)
    return {"healthy": np.stack(out_h), "damaged": np.stack(out_d)}


# --------------------------------------------------------------------------------------------------
# the tasks of a sweep
# --------------------------------------------------------------------------------------------------
def _noise_of(spec: SweepSpec, point: dict[str, float]) -> tuple[float, str]:
    snr = point.get("snr_db", spec.scenario.snr_db)
    ref = (NOISE_REFERENCES[int(point["noise_reference"])] if "noise_reference" in point
           else spec.scenario.noise_reference)
    return float(snr), ref


def task_key(task: dict[str, Any]) -> str:
    """The content key of a task: two sessions asking for the same record share it."""
    return "gearviz-sweep-" + hashlib.sha1(json.dumps(task, sort_keys=True).encode()).hexdigest()


def record_tasks(spec: SweepSpec, points: list[dict[str, float]]) -> tuple[list[dict], list[list[int]], np.ndarray,
                                                                        list[list[int]], int]:
    """The tasks of ``spec``'s points, checked before any work: ``(tasks, point indices of each task,
    area fraction of each point, healthy reference index of each task's levels, number of references)``."""
    groups = spec.record_groups(points)
    spec.check_budget(len(points), len(groups))
    tasks, members, refs = [], [], []
    area = np.empty(len(points))
    ref_index: dict[str, int] = {}
    samples = 0
    for idx in groups.values():
        sc = spec.point_scenario(points[idx[0]])
        samples = max(samples, sc.dynamics_params().n_samples)
        noise = [_noise_of(spec, points[j]) for j in idx]
        task = {"scenario": sc.to_json(), "condition": spec.condition, "noise": [list(n) for n in noise]}
        healthy = json.dumps({"pair": sc.to_dict()["pair"], "dynamics": sc.to_dict()["dynamics"], "zeta": sc.zeta,
                              "layout": sc.conditions[0].layout.to_dict(), "seeds": [sc.seed, sc.seeds],
                              "signal": [sc.n_harmonics, sc.sideband_orders]}, sort_keys=True)
        refs.append([ref_index.setdefault(healthy + repr(n), len(ref_index)) for n in noise])
        area[idx] = float(pitted_area_fraction(sc.conditions[spec.condition].layout, sc.flank_area_mm2).max())
        tasks.append(task)
        members.append(idx)
    spec.check_budget(len(points), len(groups), samples)
    return tasks, members, area, refs, len(ref_index)


def sweep(scenario: Scenario, axes: Sequence[Axis], seeds: int = 20, scheduler: str | None = None,
          progress: Progress | None = None, cancel: threading.Event | None = None, method: str = "grid", *,
          n_points: int | None = None, lhs_seed: int = 0, condition: int = -1, tooth: int | None = None,
          budget: SweepBudget = DEFAULT_BUDGET) -> SweepResult:
    """Sweep ``axes`` over ``scenario`` and measure how well every feature tells the damaged condition from the
    healthy one at each point (docs/explore.md).

    ``scheduler``: ``None`` in process, ``"local"`` a Dask ``LocalCluster``, or a scheduler address
    (:mod:`gearviz.cluster`). ``progress(done, total, partial)`` is called as records finish (counts of points;
    ``partial`` a :class:`SweepResult` of the points done so far). ``cancel``: a :class:`threading.Event` checked
    between tasks; once set, pending tasks are cancelled and the partial result is returned
    (``result.cancelled``). ``method="lhs"`` spreads ``n_points`` Latin-hypercube points over the axes' ranges.
    A sweep over ``budget`` is refused (:class:`~gearviz.errors.InputError`) before any work.
    """
    spec = SweepSpec(scenario=scenario, axes=tuple(axes), seeds=seeds, method=method, n_points=n_points,
                     lhs_seed=lhs_seed, condition=condition, tooth=tooth, budget=budget)
    return run_spec(spec, scheduler, progress, cancel)


def run_spec(spec: SweepSpec, scheduler: str | None = None, progress: Progress | None = None,
             cancel: threading.Event | None = None) -> SweepResult:
    """Run a :class:`SweepSpec` (see :func:`sweep`)."""
    scheduler = check_scheduler(scheduler)
    n = spec.n_grid()
    spec.check_budget(n, spec.n_records())   # before the points are even listed
    points = spec.points()
    tasks, members, area, refs, n_refs = record_tasks(spec, points)
    n_f = len(FEATURE_NAMES)
    damaged = np.full((len(points), spec.seeds, n_f), np.nan)
    healthy = np.full((n_refs, spec.seeds, n_f), np.nan)
    href = np.empty(len(points), dtype=int)
    for idx, r in zip(members, refs, strict=True):
        href[idx] = r
    done = np.zeros(len(points), dtype=bool)

    def result(cancelled: bool = False) -> SweepResult:
        return SweepResult(spec=spec, points=points, damaged=damaged, healthy=healthy, healthy_index=href,
                           area_fraction=area, done=done.copy(), cancelled=cancelled)

    def fill(t: int, out: dict[str, np.ndarray]) -> None:
        idx = members[t]
        damaged[idx] = out["damaged"]
        healthy[refs[t]] = out["healthy"]
        done[idx] = True
        if progress is not None:
            progress(int(done.sum()), len(points), result())

    stopped = False
    if scheduler is None:
        for t, task in enumerate(tasks):
            if cancel is not None and cancel.is_set():
                stopped = True
                break
            fill(t, record_features(task))
    else:
        stopped = _run_dask(scheduler, tasks, fill, cancel)
    return result(cancelled=stopped)


def _run_dask(scheduler: str, tasks: list[dict], fill: Callable[[int, dict], None],
              cancel: threading.Event | None) -> bool:
    """Submit ``tasks`` to Dask and ``fill`` each as it finishes; True if ``cancel`` stopped it."""
    from dask.distributed import as_completed

    keys = [task_key(t) for t in tasks]
    with dask_client(scheduler) as client:
        futures = client.map(record_features, tasks, key=keys, pure=True, retries=2)
        where: dict[str, list[int]] = {}
        for t, f in enumerate(futures):
            where.setdefault(f.key, []).append(t)
        queue = as_completed(list({f.key: f for f in futures}.values()))
        last = time.monotonic()
        while not queue.is_empty():
            if cancel is not None and cancel.is_set():
                client.cancel(futures)
                return True
            if not queue.has_ready():
                if time.monotonic() - last > SWEEP_STALL_S:
                    client.cancel(futures)
                    raise InputError("scheduler", f"the Dask cluster at {scheduler} finished no sweep task within "
                                                  f"{SWEEP_STALL_S} s (no workers?)")
                time.sleep(_POLL_S)
                continue
            for f in queue.next_batch(block=False):
                out = f.result()
                for t in where[f.key]:
                    fill(t, out)
                f.release()
            last = time.monotonic()
    return False
