"""Timing of the feature layer (docs/model.md §7): 114 features × 4 conditions once the signals exist.

Target: ``feature_matrix`` on four conditions of ~13 000-sample signals in ≤ 10 ms (median). Run on demand::

    python benchmarks/bench_features.py [--reps 200]

It prints the median (and min / 90th percentile) over the repetitions; nothing is asserted. Then the Explore sweep's
call (:func:`gearviz.sweep.run._features`): a stack of ``BATCH`` (10) noisy sets of the default scenario's healthy
record led by the reference set, as median per call and per noisy set (goal ≈ 1 ms a set: 2,000 sets/s on two
cores). Then, side by side on the same stacked signals (the hot path of ``feature_matrix``), the hand-written kernels
against the library calls they stand for (a hand-written kernel stays only where it is at least 2x faster):

* order statistics F6 (trimmed mean), F10 (median absolute deviation), F11 (IQR): rank selection vs
  ``np.sort`` + ``np.percentile`` + ``np.median``, vs one ``np.partition`` with all the ranks, and vs
  ``scipy.stats.trim_mean``/``median_abs_deviation``/``iqr``;
* the Hilbert envelope (NB4): reusing the forward ``rfft`` with a real inverse vs ``abs(scipy.signal.hilbert)``;
* average ranks (Spearman): the hand-written loop vs ``scipy.stats.rankdata(axis=-1)`` on 114 × 4 values.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from gearviz import feature_kernels as gf
from gearviz import features
from gearviz.features import feature_matrix
from gearviz.signals import envelope_from_rfft, make_signals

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
    sweep_stack(args.reps)
    compare_kernels(sets, max(20, args.reps // 4))


def sweep_stack(reps: int, batch: int = 10, snr_db: float = 10.0) -> None:
    """``feature_matrix`` as the sweep calls it: the reference noisy set and ``batch`` more of the default scenario."""
    from gearviz.pipeline import Pipeline
    from gearviz.scenario import Scenario
    from gearviz.signals import unit_noise, with_noise

    sc = Scenario()
    pipe = Pipeline()
    geo, lay, dyn = sc.geometry(), sc.conditions[0].layout, sc.dynamics_params()
    clean = pipe.signals(geo, lay, dyn, None, None, sc.n_harmonics, sc.sideband_orders)
    theta = pipe.record(geo, lay, dyn).theta
    sets = [with_noise(clean, unit_noise(theta, clean.n_rev, clean.Z1, seed, sc.n_harmonics, sc.sideband_orders),
                       snr_db) for seed in range(batch + 1)]
    fs = clean.fs
    for _ in range(5):
        feature_matrix(sets, fs)
    ms = np.empty(reps)
    for r in range(reps):
        t0 = time.perf_counter()
        feature_matrix(sets, fs)
        ms[r] = 1e3 * (time.perf_counter() - t0)
    print(f"sweep stack, {batch} noisy sets + the reference, {clean.raw.size} samples, {snr_db:g} dB: median "
          f"{np.median(ms):.2f} ms a call (p90 {np.percentile(ms, 90):.2f} ms), {np.median(ms) / batch:.3f} ms a noisy "
          f"set (goal ~1 ms)")


def _median_ms(fn, reps: int) -> float:
    for _ in range(3):
        fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def _order_stats_hand(x: np.ndarray, trim: float = features.TRIM_PROPORTION) -> np.ndarray:
    """F6, F10, F11 as ``feature_kernels._block`` computes them (rank selection, numpy's percentile interpolation)."""
    n = x.shape[1]
    s = x.copy()
    w = np.empty_like(x)
    lc = int(trim * n)
    q1, q3 = gf._percentile_ranks(n, 25.0), gf._percentile_ranks(n, 75.0)
    h = n // 2
    ranks = {h, h - 1 if n % 2 == 0 else h, q1[0], q1[1], q3[0], q3[1]} | ({lc, n - lc} if lc else set())
    gf._select(s, sorted(ranks))
    trimmed = s[:, lc:n - lc].mean(axis=1)
    med = gf._median_of_selected(s)
    iqr = gf._lerp(s[:, q3[0]], s[:, q3[1]], q3[2]) - gf._lerp(s[:, q1[0]], s[:, q1[1]], q1[2])
    np.subtract(med[:, None], s[:, :h], out=w[:, :h])
    np.subtract(s[:, h:], med[:, None], out=w[:, h:])
    gf._select(w, [h] if n % 2 else [h - 1, h])
    return np.stack([trimmed, gf._median_of_selected(w), iqr])


def _order_stats_numpy(x: np.ndarray, trim: float = features.TRIM_PROPORTION) -> np.ndarray:
    """The same from one ``np.sort`` and numpy's percentile/median."""
    n = x.shape[1]
    lc = int(trim * n)
    s = np.sort(x, axis=1)
    q1, med, q3 = np.percentile(s, [25.0, 50.0, 75.0], axis=1)
    mad = np.median(np.abs(s - med[:, None]), axis=1)
    return np.stack([s[:, lc:n - lc].mean(axis=1), mad, q3 - q1])


def _order_stats_partition(x: np.ndarray, trim: float = features.TRIM_PROPORTION) -> np.ndarray:
    """The same from numpy's partition-based percentile/median (no full sort) and one multi-kth partition."""
    n = x.shape[1]
    lc = int(trim * n)
    q1, med, q3 = np.percentile(x, [25.0, 50.0, 75.0], axis=1)
    mad = np.median(np.abs(x - med[:, None]), axis=1)
    trimmed = np.partition(x, [lc, n - lc - 1], axis=1)[:, lc:n - lc].mean(axis=1) if lc else x.mean(axis=1)
    return np.stack([trimmed, mad, q3 - q1])


def _order_stats_multi_kth(x: np.ndarray, trim: float = features.TRIM_PROPORTION) -> np.ndarray:
    """The same from one ``np.partition`` with every rank at once (and one more for the median absolute deviation)."""
    n = x.shape[1]
    lc = int(trim * n)
    q1, q3 = gf._percentile_ranks(n, 25.0), gf._percentile_ranks(n, 75.0)
    h = n // 2
    ranks = sorted({h, h - 1 if n % 2 == 0 else h, q1[0], q1[1], q3[0], q3[1]} | ({lc, n - lc} if lc else set()))
    s = np.partition(x, ranks, axis=-1)
    trimmed = s[:, lc:n - lc].mean(axis=1)
    med = gf._median_of_selected(s)
    iqr = gf._lerp(s[:, q3[0]], s[:, q3[1]], q3[2]) - gf._lerp(s[:, q1[0]], s[:, q1[1]], q1[2])
    w = np.partition(np.abs(s - med[:, None]), [h] if n % 2 else [h - 1, h], axis=-1)
    return np.stack([trimmed, gf._median_of_selected(w), iqr])


def _order_stats_scipy(x: np.ndarray, trim: float = features.TRIM_PROPORTION) -> np.ndarray:
    from scipy import stats

    return np.stack([stats.trim_mean(x, trim, axis=1), stats.median_abs_deviation(x, axis=1), stats.iqr(x, axis=1)])


def _average_ranks_loop(a: np.ndarray) -> np.ndarray:
    """The hand-written average ranks gearviz had before (a loop over rows)."""
    order = np.argsort(a, axis=-1, kind="stable")
    srt = np.take_along_axis(a, order, axis=-1)
    n = a.shape[-1]
    out = np.empty(a.shape, dtype=float)
    for o, v, r in zip(order.reshape(-1, n), srt.reshape(-1, n), out.reshape(-1, n), strict=True):
        new = np.r_[True, v[1:] != v[:-1]]
        starts = np.flatnonzero(new)
        ends = np.r_[starts[1:], n]
        r[o] = ((starts + ends + 1) / 2.0)[np.cumsum(new) - 1]
    return out


def compare_kernels(sets: list, reps: int) -> None:
    """Hand-written kernels against the library, on the stacked 16 signals of four conditions."""
    import scipy.signal
    from scipy import stats

    x = np.stack([s[k] for s in sets for k in ("raw", "res", "diff", "fsb")])
    b = np.stack([s["fsb"] for s in sets])
    z = np.fft.rfft(b, axis=1)
    hand = _order_stats_hand(x)
    scale = np.abs(x).max()
    for other in (_order_stats_numpy, _order_stats_multi_kth, _order_stats_partition, _order_stats_scipy):
        assert np.allclose(hand, other(x), rtol=0, atol=1e-12 * scale), other.__name__
    assert np.allclose(envelope_from_rfft(b, z), np.abs(scipy.signal.hilbert(b, axis=1)), rtol=0, atol=1e-12 * b.max())
    v = np.random.default_rng(0).normal(size=(114, 4))
    assert np.array_equal(_average_ranks_loop(v), stats.rankdata(v, axis=-1))
    rows = [
        (f"F6/F10/F11 order statistics, 16 x {x.shape[1]}", _median_ms(lambda: _order_stats_hand(x), reps),
         _median_ms(lambda: _order_stats_numpy(x), reps), "np.sort + np.percentile + np.median"),
        ("", None, _median_ms(lambda: _order_stats_multi_kth(x), reps), "np.partition with all ranks at once"),
        ("", None, _median_ms(lambda: _order_stats_partition(x), reps), "np.percentile + np.median + np.partition"),
        ("", None, _median_ms(lambda: _order_stats_scipy(x), reps), "scipy.stats trim_mean + median_abs_deviation + iqr"),
        (f"Hilbert envelope, 4 x {b.shape[1]} (rfft given)", _median_ms(lambda: envelope_from_rfft(b, z), reps),
         _median_ms(lambda: np.abs(scipy.signal.hilbert(b, axis=1)), reps), "abs(scipy.signal.hilbert)"),
        ("", _median_ms(lambda: envelope_from_rfft(b, np.fft.rfft(b, axis=1)), reps), None, "(hand-written incl. its rfft)"),
        ("average ranks, 114 x 4", _median_ms(lambda: _average_ranks_loop(v), reps),
         _median_ms(lambda: stats.rankdata(v, axis=-1), reps), "scipy.stats.rankdata(axis=-1)"),
    ]
    print("\nkernel                                        hand-written   library   ratio  library call")
    for name, h, lib_ms, what in rows:
        hs = f"{h:9.3f} ms" if h is not None else " " * 12
        ls = f"{lib_ms:7.3f} ms" if lib_ms is not None else " " * 10
        ratio = f"{lib_ms / h:6.1f}x" if h and lib_ms else " " * 7
        print(f"{name:<44}{hs}  {ls} {ratio}  {what}")


if __name__ == "__main__":
    main()
