"""The vectorised pass behind :mod:`gearviz.features`: indicators F1–F26 and the moments of the gear metrics for a
stack of equal-length signals at once (docs/model.md §7), with per-thread scratch arrays. Internal: inputs are
validated by :mod:`gearviz.features`.
"""

from __future__ import annotations

import enum
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .spectra import envelope_from_rfft, one_sided_scale


class Column(enum.IntEnum):
    """Columns of the F1–F26 block of :func:`_block`: column ``Column.X`` is indicator F(``Column.X`` + 1)."""

    MAXIMUM = 0  # F1
    MINIMUM = 1  # F2
    MEAN = 2  # F3
    PEAK_TO_PEAK = 3  # F4
    HARMONIC_MEAN = 4  # F5
    TRIMMED_MEAN = 5  # F6
    VARIANCE = 6  # F7
    STD = 7  # F8
    MEAN_ABS_DEV = 8  # F9
    MEDIAN_ABS_DEV = 9  # F10
    IQR = 10  # F11
    PEAK_TO_RMS = 11  # F12
    SKEWNESS = 12  # F13
    KURTOSIS = 13  # F14
    SHAPE_FACTOR = 14  # F15
    CREST_FACTOR = 15  # F16
    CLEARANCE_FACTOR = 16  # F17
    IMPULSE_FACTOR = 17  # F18
    M3 = 18  # F19
    M4 = 19  # F20
    RMS = 20  # F21
    ENERGY_KURTOSIS = 21  # F22
    MEAN_AMPLITUDE = 22  # F23
    FREQ_CENTRE = 23  # F24
    RMS_FREQ = 24  # F25
    STD_FREQ = 25  # F26


class _Workspace(threading.local):
    """Per-thread scratch arrays reused between calls.

    Several simultaneously live temporaries of a few MB are otherwise served by fresh ``mmap`` pages on
    every call, and the page faults cost more than the arithmetic (measured: ×4 on the sqrt pass). Each
    name keeps only its latest shape: about 10 MB per thread for 4 conditions of 13 500 samples.
    """

    def __init__(self) -> None:
        self.bufs: dict[str, NDArray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type = float) -> NDArray:
        a = self.bufs.get(name)
        if a is None or a.shape != shape or a.dtype != np.dtype(dtype):
            a = np.empty(shape, dtype=dtype)
            self.bufs[name] = a
        return a


_WS = _Workspace()


# Order statistics (F6, F10, F11) by rank selection rather than np.sort + np.percentile + np.median: 2.5 ms
# against 5.2 ms (2.1x; scipy.stats trim_mean + median_abs_deviation + iqr 13.4 ms; one np.partition with every
# rank 3.5-4x the selection) on the 16 stacked signals of four conditions (benchmarks/bench_features.py,
# docs/benchmarks.md#hand-written-kernels-against-library-calls). Tested against scipy.stats and np.percentile
# (tests/core/test_features.py).
def _lerp(a: NDArray, b: NDArray, t: float) -> NDArray:
    """numpy's percentile interpolation ``_lerp`` (same rounding as ``np.percentile``)."""
    d = b - a
    return a + d * t if t < 0.5 else b - d * (1.0 - t)


def _select(p: NDArray, ranks: Sequence[int], lo: int = 0, hi: int | None = None) -> None:
    """Partition every row of ``p`` in place so that each of the sorted ``ranks`` holds its order statistic.

    Afterwards ``p[:, r]`` is the ``r``-th smallest value of the row for every ``r`` in ``ranks`` and the
    values before (after) it are not larger (smaller). Successive single-``kth`` partitions on shrinking
    blocks, because numpy's SIMD selection serves one ``kth`` at a time (a multi-``kth`` partition costs 3.5–4 times as
    much here, a full sort 2–5 times, between runs).
    """
    hi = p.shape[1] if hi is None else hi
    if not ranks:
        return
    m = len(ranks) // 2
    r = ranks[m]
    blk = p[:, lo:hi]
    if r in (lo, hi - 1):  # an end of the block: a min/max and a swap is enough
        end = 0 if r == lo else -1
        j = blk.argmin(axis=1) if r == lo else blk.argmax(axis=1)
        rows = np.arange(blk.shape[0])
        vals = blk[rows, j]
        tmp = blk[:, end].copy()
        blk[rows, j] = tmp
        blk[:, end] = vals
    else:
        blk.partition(r - lo, axis=1)
    _select(p, ranks[:m], lo, r)
    _select(p, ranks[m + 1:], r + 1, hi)


def _percentile_ranks(n: int, q: float) -> tuple[int, int, float]:
    """Ranks and weight of numpy's linear percentile ``q`` (0–100) of ``n`` values."""
    pos = q / 100.0 * (n - 1)
    lo = int(math.floor(pos))
    return lo, min(lo + 1, n - 1), pos - lo


def _median_of_selected(p: NDArray) -> NDArray:
    """Median per row once ranks ``n//2`` (and ``n//2 − 1`` for even ``n``) are selected (as ``np.median``)."""
    n = p.shape[1]
    h = n // 2
    return p[:, h].copy() if n % 2 else (p[:, h - 1] + p[:, h]) / 2.0


@dataclass(frozen=True)
class _Block:
    """Results of one vectorised pass over stacked signals of equal length."""

    ind: NDArray        # (S, 26) F1–F26
    m2: NDArray         # (S,) central moments (1/N)
    m4: NDArray
    m6: NDArray
    m8: NDArray
    env_m2: NDArray     # (E,) envelope central moments for the rows asked
    env_m4: NDArray


def _envelope_from_rfft(b: NDArray, z: NDArray) -> NDArray:
    """|b + jH(b)| per row (:func:`gearviz.signals.envelope_from_rfft`) into workspace arrays."""
    return envelope_from_rfft(b, z, spec=_WS.get("hilbert_spec", z.shape, complex), out=_WS.get("envelope", b.shape),
                              square=_WS.get("envelope_b2", b.shape))


def _central_moments(x: NDArray, mean: NDArray, w: NDArray, w2: NDArray, high_rows: slice, odd: bool = True
                     ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, NDArray]:
    """m2, m3, mean |x − x̄|, m4 of every row and m6, m8 of ``high_rows`` (1/N moments; the one kernel).

    ``w`` and ``w2`` are scratch arrays of ``x``'s shape; afterwards ``w2`` holds (x − x̄)² and ``w`` (x − x̄)⁴.
    ``odd=False`` leaves m3 and mean |x − x̄| out (empty arrays).
    """
    n = x.shape[1]
    np.subtract(x, mean[:, None], out=w)
    np.multiply(w, w, out=w2)
    m2 = w2.mean(axis=1)
    m3 = mad = np.empty(0)
    if odd:
        m3 = np.einsum("ij,ij->i", w2, w) / n
        np.abs(w, out=w)
        mad = w.mean(axis=1)
    np.multiply(w2, w2, out=w)
    m4 = w.mean(axis=1)
    m6 = np.einsum("ij,ij->i", w[high_rows], w2[high_rows]) / n
    m8 = np.einsum("ij,ij->i", w[high_rows], w[high_rows]) / n
    return m2, m3, mad, m4, m6, m8


def _block(x: NDArray, fs: float, trim: float, high_rows: slice = slice(0, 0),
           env_rows: slice = slice(0, 0), overwrite_x: bool = False) -> _Block:
    """F1–F26 of each row of ``x`` and the moments the gear metrics need, in one pass over the rows.

    ``m2``, ``m4`` are returned for every row, ``m6``, ``m8`` for ``high_rows`` (DIFF), and the envelope's
    ``m2``, ``m4`` for ``env_rows`` (FSB). Scratch arrays come from the per-thread workspace. The order statistics
    come last: with ``overwrite_x`` the rows of ``x`` are partitioned in place rather than in a copy (afterwards
    each row holds its values in another order).
    """
    n_rows, n = x.shape
    shape = x.shape
    out = np.empty((n_rows, len(Column)))
    w = _WS.get("w", shape)
    w2 = _WS.get("w2", shape)

    mean = x.mean(axis=1)
    out[:, Column.MEAN] = mean
    np.divide(1.0, x, out=w)
    out[:, Column.HARMONIC_MEAN] = n / w.sum(axis=1)
    # central moments
    m2, m3, out[:, Column.MEAN_ABS_DEV], m4, m6, m8 = _central_moments(x, mean, w, w2, high_rows)
    out[:, Column.VARIANCE] = m2
    out[:, Column.STD] = np.sqrt(m2)
    out[:, Column.SKEWNESS] = m3 / m2 ** 1.5
    out[:, Column.KURTOSIS] = m4 / (m2 * m2)
    out[:, Column.M3] = m3
    out[:, Column.M4] = m4
    # RMS-based factors (those with the extremes after the order statistics)
    rms = np.sqrt(m2 + mean * mean)  # (1/N)Σx² = m2 + x̄², a sum of non-negative terms: no cancellation
    np.abs(x, out=w)
    mabs = w.mean(axis=1)
    np.sqrt(w, out=w)
    msqrt = w.mean(axis=1)
    out[:, Column.SHAPE_FACTOR] = rms / mabs
    out[:, Column.RMS] = rms
    # F22: energy operator x(n)² − x(n−1)x(n+1), circular, then its kurtosis
    np.multiply(x, x, out=w)
    np.multiply(x[:, :-2], x[:, 2:], out=w2[:, 1:-1])
    w[:, 1:-1] -= w2[:, 1:-1]
    w[:, 0] -= x[:, -1] * x[:, 1]
    w[:, -1] -= x[:, -2] * x[:, 0]
    w -= w.mean(axis=1, keepdims=True)
    np.multiply(w, w, out=w)
    t2 = w.mean(axis=1)
    out[:, Column.ENERGY_KURTOSIS] = (np.einsum("ij,ij->i", w, w) / n) / (t2 * t2)
    # F23–F26: one-sided amplitude spectrum, f in Hz
    k = n // 2 + 1
    z = _WS.get("rfft", (n_rows, k), complex)
    np.fft.rfft(x, axis=1, out=z)
    amp = one_sided_scale(z, n, _WS.get("amp", (n_rows, k)))
    f = np.arange(k, dtype=float) * (fs / n)
    sa = amp.sum(axis=1)
    fc = (amp @ f) / sa
    f2 = (amp @ (f * f)) / sa
    out[:, Column.MEAN_AMPLITUDE] = sa / k
    out[:, Column.FREQ_CENTRE] = fc
    out[:, Column.RMS_FREQ] = np.sqrt(f2)
    # Σ(f − F24)²X / ΣX expanded as F25² − F24²; rounding leaves |error| ≲ 4ε·F25², clipped at 0
    out[:, Column.STD_FREQ] = np.sqrt(np.maximum(f2 - fc * fc, 0.0))
    # envelope moments (NB4) for the rows asked, reusing the forward transform
    e = _envelope_from_rfft(x[env_rows], z[env_rows])
    n_env = e.shape[0]
    env_m2, _, _, env_m4, _, _ = _central_moments(e, e.mean(axis=1), w[:n_env], w2[:n_env], slice(0, 0), odd=False)
    # order statistics, last (they reorder the rows): selection of the ranks F6, F10, F11 need (no full sort); the
    # extremes F1, F2 are then the max (min) of the block above (below) the highest (lowest) rank selected
    lc = int(trim * n)
    q1 = _percentile_ranks(n, 25.0)
    q3 = _percentile_ranks(n, 75.0)
    h = n // 2
    ranks = {h, h - 1 if n % 2 == 0 else h, q1[0], q1[1], q3[0], q3[1]}
    if lc:
        ranks |= {lc, n - lc}
    if overwrite_x:
        s = x
    else:
        s = _WS.get("sorted", shape)
        s[...] = x
    _select(s, sorted(ranks))
    mn, mx = s[:, :min(ranks) + 1].min(axis=1), s[:, max(ranks):].max(axis=1)
    absmax = np.maximum(np.abs(mx), np.abs(mn))
    out[:, Column.MAXIMUM] = mx
    out[:, Column.MINIMUM] = mn
    out[:, Column.PEAK_TO_PEAK] = mx - mn
    out[:, Column.PEAK_TO_RMS] = absmax / rms
    out[:, Column.CREST_FACTOR] = mx / rms
    out[:, Column.CLEARANCE_FACTOR] = absmax / (msqrt * msqrt)
    out[:, Column.IMPULSE_FACTOR] = absmax / mabs
    out[:, Column.TRIMMED_MEAN] = s[:, lc:n - lc].mean(axis=1)
    med = _median_of_selected(s)
    out[:, Column.IQR] = _lerp(s[:, q3[0]], s[:, q3[1]], q3[2]) - _lerp(s[:, q1[0]], s[:, q1[1]], q1[2])
    # |x − median| without an abs pass: the rows are split at rank h, values below it are ≤ the median, above ≥
    np.subtract(med[:, None], s[:, :h], out=w[:, :h])
    np.subtract(s[:, h:], med[:, None], out=w[:, h:])
    _select(w, [h] if n % 2 else [h - 1, h])
    out[:, Column.MEDIAN_ABS_DEV] = _median_of_selected(w)
    return _Block(ind=out, m2=m2, m4=m4, m6=m6, m8=m8, env_m2=env_m2, env_m4=env_m4)


def _indicators_rows(x: NDArray, fs: float, trim: float) -> NDArray:
    """F1–F26 of each row of ``x``: array (n_rows, 26)."""
    return _block(x, fs, trim).ind


def _central_moments_rows(a: NDArray, orders: tuple[int, ...]) -> dict[int, NDArray]:
    """Central moments (1/N) of each row for the even ``orders`` (subset of 2, 4, 6, 8), by :func:`_central_moments`."""
    w, w2 = np.empty_like(a), np.empty_like(a)
    m2, _, _, m4, m6, m8 = _central_moments(a, a.mean(axis=1), w, w2, slice(None) if max(orders) > 4 else slice(0, 0))
    return {2: m2, 4: m4, 6: m6, 8: m8}
