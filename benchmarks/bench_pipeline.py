"""Benchmark the cached pipeline (features, ranking, studies) and `gearviz reproduce`.

Prints: the median wall time of a change of SNR through the pipeline end to end (noise → signals →
features → ranking; the simulations are cached), of a change of damping ratio (4 re-simulations), of a
one-condition pit edit, of the feature matrix alone, and the per-stage times of `gearviz reproduce`.

    python benchmarks/bench_pipeline.py [--repeat 15] [--seeds 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from gearviz.features import feature_matrix
from gearviz.pipeline import Pipeline
from gearviz.pitting import Pit
from gearviz.reproduce import reproduce
from gearviz.scenario import Condition, Scenario


def _median_ms(fn, repeat: int) -> float:
    ts = []
    for i in range(repeat):
        t0 = time.perf_counter()
        fn(i)
        ts.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--seeds", type=int, default=5)
    a = ap.parse_args()
    pipe = Pipeline()
    sc = Scenario()
    pipe.run(sc)

    snr = _median_ms(lambda i: pipe.run(sc.replace(snr_db=-10.0 + 0.37 * i)), a.repeat)
    zeta = _median_ms(lambda i: pipe.run(sc.replace(zeta=0.02 + 0.003 * i)), a.repeat)

    def edit(i: int) -> None:
        conds = list(sc.conditions)
        conds[2] = Condition(conds[2].name, conds[2].layout.with_tooth(12, [Pit(4.5, 19.0, 0.3 + 0.01 * i, 0.5)]))
        pipe.run(sc.replace(conditions=tuple(conds)))

    pit = _median_ms(edit, a.repeat)
    sets = [pipe.signal_set(sc, i) for i in range(4)]
    feats = _median_ms(lambda i: feature_matrix(sets, sets[0].fs), a.repeat)
    print(f"pipeline, default scenario (4 conditions, 4 revolutions at 100 kHz), median of {a.repeat}")
    print(f"  SNR change end to end        {snr:8.1f} ms   target <= 100 ms")
    print(f"  damping change (4 sims)      {zeta:8.1f} ms")
    print(f"  pit edit on one condition    {pit:8.1f} ms")
    print(f"  114 features x 4 conditions  {feats:8.1f} ms   target <= 10 ms")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        stages = reproduce(d, seeds=a.seeds, quiet=True)
        total = time.perf_counter() - t0
    print(f"gearviz reproduce --seeds {a.seeds}: {total:.1f} s in all (target <= 60 s)")
    for k, v in stages.items():
        print(f"  {k:<10} {v:6.2f} s")


if __name__ == "__main__":
    main()
