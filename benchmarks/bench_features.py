"""Timing of the feature layer (docs/model.md §7): 114 features × 4 conditions once the signals exist.

Target: ``feature_matrix`` on four conditions of ~13 000-sample signals in ≤ 10 ms (median). Run on demand::

    python benchmarks/bench_features.py [--reps 200]

It prints the median (and min / 90th percentile) over the repetitions; nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from gearviz.features import feature_matrix
from gearviz.signals import make_signals

FS = 100e3          # Hz, docs/model.md §1.2
F_SHAFT = 18.4 * 31 / 19  # pinion speed [Hz]
Z1 = 19
N_REV = 4


def synthetic_record(severity: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A gear-like record: static offset, mesh harmonics, and a once-per-rev dip at a 'pitted' tooth."""
    n = int(N_REV * FS / F_SHAFT)  # 13 324 samples: four revolutions less a fraction of a sample
    t = np.arange(n) / FS
    theta = 2 * np.pi * F_SHAFT * t
    rng = np.random.default_rng(seed)
    y = 8.4e-7 + sum(1e-8 / h * np.cos(h * Z1 * theta + rng.uniform(0, 2 * np.pi)) for h in range(1, 6))
    tooth = np.mod(theta, 2 * np.pi) - 2 * np.pi * 7 / Z1
    y = y - severity * 5e-9 * np.exp(-(tooth / 0.05) ** 2) * np.cos(Z1 * theta)
    return t, theta, y


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=200)
    args = parser.parse_args()

    t0 = time.perf_counter()
    sets = [make_signals(*synthetic_record(sev, seed), N_REV, Z1, snr_db=10.0, seed=seed)
            for seed, sev in enumerate((0.0, 0.146, 0.292, 0.584))]
    t_sig = (time.perf_counter() - t0) / len(sets)
    fs = sets[0].fs
    print(f"signals: {len(sets)} conditions, {sets[0].raw.size} samples each "
          f"({sets[0].points_per_rev} points/rev), make_signals {1e3 * t_sig:.1f} ms per record")

    for _ in range(5):  # warm-up: imports, FFT plans, workspace
        feature_matrix(sets, fs)
    times = []
    for _ in range(args.reps):
        t0 = time.perf_counter()
        m = feature_matrix(sets, fs)
        times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    print(f"feature_matrix {m.shape}: median {statistics.median(ms):.2f} ms, min {ms.min():.2f} ms, "
          f"p90 {np.percentile(ms, 90):.2f} ms over {args.reps} repetitions (target <= 10 ms)")


if __name__ == "__main__":
    main()
