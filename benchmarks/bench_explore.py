"""Benchmark the Explore tab's drawing work: what a partial or final redraw of the maps costs by sweep size, and the
share of a sweep's time the view adds (an in-process sweep through :class:`ExploreView` against ``run_spec`` alone).

    python benchmarks/bench_explore.py

Prints medians of ``--repeat`` runs: the metrics of a result (effect size, AUC, POD of every point and feature: once
per result), the maps' data (``ExploreView._frames``: feature order, heat map, axis × axis map, curves) for grids of
60 to 2,000 points (synthetic features, 10 seeds), and one real 21-point sweep with and without the view. A partial
redraw waits four times its own cost (the view's throttle), so the drawing stays under a fifth of a sweep's time.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from gearviz.sweep import SweepResult, SweepSpec, parse_axis, run_spec, single_pit_scenario
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.explore_view import ExploreView


def _synthetic(n_radius: int, n_snr: int, seeds: int = 10) -> SweepResult:
    sc = single_pit_scenario()
    spec = SweepSpec(scenario=sc, axes=(parse_axis(f"radius_mm=0.1:1.8:{n_radius}", sc, 1),
                                        parse_axis(f"snr_db=-10:40:{n_snr}")), seeds=seeds, condition=1)
    pts = spec.points()
    n = len(pts)
    rng = np.random.default_rng(0)
    shift = np.linspace(0, 3, n)[:, None, None]
    return SweepResult(spec=spec, points=pts, damaged=rng.normal(size=(n, seeds, 114)) + shift,
                       healthy=rng.normal(size=(1, seeds, 114)), healthy_index=np.zeros(n, int),
                       area_fraction=np.linspace(0.001, 0.05, n), done=np.ones(n, bool))


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    view = ExploreView(SessionState())
    print(f"{'points':>7} {'metrics [s]':>12} {'maps data [s]':>14}")
    for n_radius, n_snr in ((30, 2), (100, 5), (100, 20)):
        def metrics(nr=n_radius, ns=n_snr):
            r = _synthetic(nr, ns)
            r.pod, r.auc, r.effect_size   # noqa: B018 - computed and memoised
            return r
        t_metrics = _median(metrics, args.repeat)
        res = metrics()
        t_frames = _median(lambda r=res: view._frames(r), args.repeat)
        print(f"{len(res.points):>7,} {t_metrics:>12.3f} {t_frames:>14.3f}")
    sc = single_pit_scenario()
    spec = SweepSpec(scenario=sc, axes=(parse_axis("radius_mm=0.25:1.75:7", sc, 1), parse_axis("snr_db=0:40:3")),
                     seeds=10, condition=1)
    run_spec(spec)    # warm the caches: both timings below re-use the same records
    t_core = _median(lambda: run_spec(spec), args.repeat)
    v = ExploreView(SessionState())
    v.__panel__()
    t_view = _median(v.start, args.repeat)
    print(f"21-point sweep x 10 seeds (cached records): run_spec {t_core:.3f} s, through the view {t_view:.3f} s "
          f"(ratio {t_view / t_core:.2f})")


if __name__ == "__main__":
    main()
