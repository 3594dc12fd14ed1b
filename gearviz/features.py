"""The 36 condition indicators and the 114 features of the paper's Table 3 (docs/model.md §7).

Notation: ``x`` a signal of ``N`` samples, ``x̄`` its mean, ``m_p = (1/N) Σ(x − x̄)^p`` its ``p``-th central
moment (biased, 1/N), ``RMS = √((1/N) Σ x²)`` (not centred), ``X(k)`` its one-sided amplitude spectrum on the
lines ``k = 0 … ⌊N/2⌋`` (:func:`gearviz.signals.amplitude_spectrum`: a sine of amplitude ``A`` on a bin reads
``A``), ``f(k) = k·fs/N`` in Hz and ``K = ⌊N/2⌋ + 1`` the number of lines.

====  ==========================  ===================================================================
 F    name                        definition (choice recorded)
====  ==========================  ===================================================================
F1    maximum                     max x
F2    minimum                     min x
F3    mean                        x̄
F4    peak-to-peak                max x − min x
F5    harmonic mean               N / Σ(1/x), literal (unstable on zero-mean signals; may be ±inf/NaN)
F6    trimmed mean                mean of the sorted x without ``int(p·N)`` samples at each end,
                                  p = 0.05 (``scipy.stats.trim_mean(x, 0.05)``), p a parameter
F7    variance                    m_2 (1/N)
F8    standard deviation          √m_2 (1/N)
F9    mean absolute deviation     mean |x − x̄|
F10   median absolute deviation   median |x − median x| (scale 1, ``scipy.stats.median_abs_deviation``)
F11   interquartile range         Q3 − Q1, ``np.percentile`` linear (= ``scipy.stats.iqr``)
F12   peak-to-RMS                 max|x| / RMS
F13   skewness                    m_3 / m_2^1.5 (``scipy.stats.skew``, bias=True)
F14   kurtosis                    m_4 / m_2² (not excess; ``scipy.stats.kurtosis``, fisher=False, bias=True)
F15   shape factor                RMS / mean|x|
F16   crest factor                max x / RMS (signed maximum, docs/model.md §7)
F17   clearance factor            max|x| / (mean √|x|)²
F18   impulse factor              max|x| / mean|x|
F19   third central moment        m_3
F20   fourth central moment       m_4
F21   RMS                         √((1/N) Σ x²)
F22   energy operator             kurtosis (as F14) of Δx(n) = x(n)² − x(n−1)·x(n+1), indices circular
F23   mean spectral amplitude     Σ X / K (DC and Nyquist lines included)
F24   frequency centre            Σ f·X / Σ X  [Hz]
F25   RMS frequency               √(Σ f²·X / Σ X)  [Hz]
F26   standard-deviation freq.    √(Σ (f − F24)²·X / Σ X)  [Hz], evaluated as √max(F25² − F24², 0)
F27   NA4        (on RES)         m_4(r) / m_2(r)²  = N Σ(r − r̄)⁴ / (Σ(r − r̄)²)²
F28   NA4*       (on RES)         m_4(r) / m_2(r′)², r′ the healthy record's RES
F29   FM4        (on DIFF)        m_4(d) / m_2(d)²
F30   FM4*       (on DIFF)        m_4(d) / m_2(d′)²
F31   M6A        (on DIFF)        m_6(d) / m_2(d)³  = N² Σ(d − d̄)⁶ / (Σ(d − d̄)²)³
F32   M6A*       (on DIFF)        m_6(d) / m_2(d′)³
F33   M8A        (on DIFF)        m_8(d) / m_2(d)⁴  = N³ Σ(d − d̄)⁸ / (Σ(d − d̄)²)⁴
F34   M8A*       (on DIFF)        m_8(d) / m_2(d′)⁴
F35   NB4        (on FSB)         m_4(e) / m_2(e)², e = |b + jH(b)| the envelope of FSB b
F36   NB4*       (on FSB)         m_4(e) / m_2(e′)², e′ the healthy record's FSB envelope
====  ==========================  ===================================================================

Choices (docs/model.md §7; these settle what the paper leaves open):

* The gear metrics are moment ratios with per-sample (1/N) moments, so a starred metric uses the healthy
  record's variance ``m_2′`` (per its own length): ``NA4* = m_4 / m_2′²``. With ``M = 1`` record (docs/model.md §7)
  and the record as its own healthy record, every starred metric equals its unstarred one.
* M6A and M8A are central (``d − d̄``), as in the literature (Zakrajsek 1993); DIFF has its DC bin zeroed,
  so this equals the literal ``N² Σd⁶/(Σd²)³`` of docs/model.md §7 to round-off.
* Non-finite results are allowed (F5 on zero-mean signals; a ratio on an all-zero signal gives NaN); no
  warning is issued and nothing raises for a valid (finite, 1-D, ≥ 3 samples) signal. The ranking layer
  (docs/model.md §8) reports such features as unscored.

Features (114): F1–F26 on each of RAW, RES, DIFF, FSB (``RAW-F1`` … ``FSB-F26``), F27–F28 on RES,
F29–F34 on DIFF, F35–F36 on FSB; order in :data:`FEATURE_NAMES`.
"""

from __future__ import annotations

import math
import numbers
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, check_range
from .signals import SIGNAL_KEYS, SIGNAL_LABELS, envelope, envelope_from_rfft, one_sided_scale

__all__ = [
    "Indicator",
    "INDICATORS",
    "FEATURE_NAMES",
    "SIGNAL_LABELS",
    "TRIM_PROPORTION",
    "feature_index",
    "signal_indicators",
    "normalized_moment",
    "envelope_batch",
    "gear_metrics",
    "feature_matrix",
]

#: Default trimmed-mean proportion cut from *each* tail for F6 (10 % in total).
TRIM_PROPORTION: float = 0.05

_ALL4 = tuple(SIGNAL_LABELS[k] for k in SIGNAL_KEYS)   # RAW, RES, DIFF, FSB (labels of gearviz.signals)


@dataclass(frozen=True)
class Indicator:
    """Metadata of one indicator of Table 3 (docs/model.md §7).

    Attributes
    ----------
    number
        1 … 36.
    key
        ``"F<number>"``.
    name
        Short name.
    formula
        Definition as implemented (plain text).
    signals
        Signal labels (``"RAW"``, ``"RES"``, ``"DIFF"``, ``"FSB"``) it is computed on.
    """

    number: int
    key: str
    name: str
    formula: str
    signals: tuple[str, ...]


_META: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("maximum", "max x", _ALL4),
    ("minimum", "min x", _ALL4),
    ("mean", "(1/N) Σ x", _ALL4),
    ("peak-to-peak", "max x − min x", _ALL4),
    ("harmonic mean", "N / Σ(1/x) (literal; unstable on zero-mean signals)", _ALL4),
    ("trimmed mean", "mean of sorted x without int(0.05·N) samples at each end", _ALL4),
    ("variance", "(1/N) Σ(x − x̄)²", _ALL4),
    ("standard deviation", "√((1/N) Σ(x − x̄)²)", _ALL4),
    ("mean absolute deviation", "mean |x − x̄|", _ALL4),
    ("median absolute deviation", "median |x − median x|", _ALL4),
    ("interquartile range", "Q3 − Q1 (linear percentiles)", _ALL4),
    ("peak-to-RMS", "max|x| / RMS", _ALL4),
    ("skewness", "m3 / m2^1.5", _ALL4),
    ("kurtosis", "m4 / m2² (not excess)", _ALL4),
    ("shape factor", "RMS / mean|x|", _ALL4),
    ("crest factor", "max x / RMS", _ALL4),
    ("clearance factor", "max|x| / (mean √|x|)²", _ALL4),
    ("impulse factor", "max|x| / mean|x|", _ALL4),
    ("third central moment", "(1/N) Σ(x − x̄)³", _ALL4),
    ("fourth central moment", "(1/N) Σ(x − x̄)⁴", _ALL4),
    ("RMS", "√((1/N) Σ x²)", _ALL4),
    ("energy operator", "kurtosis of x(n)² − x(n−1)x(n+1), circular", _ALL4),
    ("mean spectral amplitude", "Σ X / K", _ALL4),
    ("frequency centre", "Σ f X / Σ X", _ALL4),
    ("RMS frequency", "√(Σ f² X / Σ X)", _ALL4),
    ("standard-deviation frequency", "√(Σ (f − F24)² X / Σ X)", _ALL4),
    ("NA4", "m4(RES) / m2(RES)²", ("RES",)),
    ("NA4*", "m4(RES) / m2(healthy RES)²", ("RES",)),
    ("FM4", "m4(DIFF) / m2(DIFF)²", ("DIFF",)),
    ("FM4*", "m4(DIFF) / m2(healthy DIFF)²", ("DIFF",)),
    ("M6A", "m6(DIFF) / m2(DIFF)³", ("DIFF",)),
    ("M6A*", "m6(DIFF) / m2(healthy DIFF)³", ("DIFF",)),
    ("M8A", "m8(DIFF) / m2(DIFF)⁴", ("DIFF",)),
    ("M8A*", "m8(DIFF) / m2(healthy DIFF)⁴", ("DIFF",)),
    ("NB4", "m4(e) / m2(e)², e = |FSB + jH(FSB)|", ("FSB",)),
    ("NB4*", "m4(e) / m2(healthy e)²", ("FSB",)),
)

#: The 36 indicators of docs/model.md §7 (index i is F(i+1)).
INDICATORS: tuple[Indicator, ...] = tuple(
    Indicator(number=i + 1, key=f"F{i + 1}", name=name, formula=formula, signals=sigs)
    for i, (name, formula, sigs) in enumerate(_META)
)

#: The 114 feature names in the fixed row order of :func:`feature_matrix`.
FEATURE_NAMES: tuple[str, ...] = (
    tuple(f"{lab}-F{i}" for lab in _ALL4 for i in range(1, 27))
    + ("RES-F27", "RES-F28")
    + tuple(f"DIFF-F{i}" for i in range(29, 35))
    + ("FSB-F35", "FSB-F36")
)

_NAME_INDEX = {name: i for i, name in enumerate(FEATURE_NAMES)}


def feature_index(name: str) -> int:
    """Row of feature ``name`` (e.g. ``"RAW-F11"``) in :func:`feature_matrix`; :class:`InputError` if unknown."""
    try:
        return _NAME_INDEX[name]
    except KeyError:
        raise InputError("feature", f"unknown feature {name!r}; names are RAW-F1 … FSB-F36 as in "
                                    "FEATURE_NAMES") from None


# --------------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------------
def _check_trim(trim_proportion: float) -> float:
    return check_range("trim_proportion", trim_proportion, 0.0, 0.5, hi_open=True)


def _check_fs(fs: float) -> float:
    return check_range("fs", fs, 0.0, lo_open=True, unit=" Hz")


def _as_batch(field: str, x: ArrayLike) -> NDArray[np.float64]:
    """2-D float array (signals along the last axis, ≥ 3 samples, finite) from 1-D or 2-D input."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, "must be an array of numbers") from None
    if a.ndim not in (1, 2):
        raise InputError(field, f"must be 1-D (one signal) or 2-D (one signal per row), got shape {a.shape}")
    if a.shape[-1] < 3:
        raise InputError(field, f"needs at least 3 samples, got {a.shape[-1]}")
    if not np.all(np.isfinite(a)):
        raise InputError(field, "must contain finite numbers only (no NaN or inf)")
    return np.atleast_2d(a)


# --------------------------------------------------------------------------------------------------
# kernels (rows are signals; all internal, inputs already validated)
# --------------------------------------------------------------------------------------------------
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
# against 5.2 ms (2.1x; scipy.stats trim_mean + median_abs_deviation + iqr 13.4 ms) on the 16 stacked signals of
# four conditions (benchmarks/bench_features.py, docs/notes.md). Tested against scipy.stats and np.percentile
# (tests/core/test_features.py).
def _lerp(a: NDArray, b: NDArray, t: float) -> NDArray:
    """numpy's percentile interpolation ``_lerp`` (same rounding as ``np.percentile``)."""
    d = b - a
    return a + d * t if t < 0.5 else b - d * (1.0 - t)


def _select(p: NDArray, ranks: Sequence[int], lo: int = 0, hi: int | None = None) -> None:
    """Partition every row of ``p`` in place so that each of the sorted ``ranks`` holds its order statistic.

    Afterwards ``p[:, r]`` is the ``r``-th smallest value of the row for every ``r`` in ``ranks`` and the
    values before (after) it are not larger (smaller). Successive single-``kth`` partitions on shrinking
    blocks, because numpy's SIMD selection serves one ``kth`` at a time (a multi-``kth`` partition or a full
    sort costs about twice as much here).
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


def _central_moments(x: NDArray, mean: NDArray, w: NDArray, w2: NDArray, high_rows: slice
                     ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, NDArray]:
    """m2, m3, mean |x − x̄|, m4 of every row and m6, m8 of ``high_rows`` (1/N moments; the one kernel).

    ``w`` and ``w2`` are scratch arrays of ``x``'s shape; afterwards ``w2`` holds (x − x̄)² and ``w`` (x − x̄)⁴.
    """
    n = x.shape[1]
    np.subtract(x, mean[:, None], out=w)
    np.multiply(w, w, out=w2)
    m2 = w2.mean(axis=1)
    m3 = np.einsum("ij,ij->i", w2, w) / n
    np.abs(w, out=w)
    mad = w.mean(axis=1)
    np.multiply(w2, w2, out=w)
    m4 = w.mean(axis=1)
    m6 = np.einsum("ij,ij->i", w[high_rows], w2[high_rows]) / n
    m8 = np.einsum("ij,ij->i", w[high_rows], w[high_rows]) / n
    return m2, m3, mad, m4, m6, m8


def _block(x: NDArray, fs: float, trim: float, high_rows: slice = slice(0, 0),
           env_rows: slice = slice(0, 0)) -> _Block:
    """F1–F26 of each row of ``x`` and the moments the gear metrics need, in one pass over the rows.

    ``m2``, ``m4`` are returned for every row, ``m6``, ``m8`` for ``high_rows`` (DIFF), and the envelope's
    ``m2``, ``m4`` for ``env_rows`` (FSB). Scratch arrays come from the per-thread workspace.
    """
    n_rows, n = x.shape
    shape = x.shape
    out = np.empty((n_rows, 26))
    w = _WS.get("w", shape)
    w2 = _WS.get("w2", shape)
    s = _WS.get("sorted", shape)

    mx = x.max(axis=1)
    mn = x.min(axis=1)
    mean = x.mean(axis=1)
    out[:, 0] = mx
    out[:, 1] = mn
    out[:, 2] = mean
    out[:, 3] = mx - mn
    np.divide(1.0, x, out=w)
    out[:, 4] = n / w.sum(axis=1)
    # order statistics: selection of the ranks F6, F10, F11 need (no full sort)
    lc = int(trim * n)
    q1 = _percentile_ranks(n, 25.0)
    q3 = _percentile_ranks(n, 75.0)
    h = n // 2
    ranks = {h, h - 1 if n % 2 == 0 else h, q1[0], q1[1], q3[0], q3[1]}
    if lc:
        ranks |= {lc, n - lc}
    s[...] = x
    _select(s, sorted(ranks))
    out[:, 5] = s[:, lc:n - lc].mean(axis=1)
    med = _median_of_selected(s)
    out[:, 10] = _lerp(s[:, q3[0]], s[:, q3[1]], q3[2]) - _lerp(s[:, q1[0]], s[:, q1[1]], q1[2])
    np.subtract(s, med[:, None], out=w)
    np.abs(w, out=w)
    _select(w, [h] if n % 2 else [h - 1, h])
    out[:, 9] = _median_of_selected(w)
    # central moments
    m2, m3, out[:, 8], m4, m6, m8 = _central_moments(x, mean, w, w2, high_rows)
    out[:, 6] = m2
    out[:, 7] = np.sqrt(m2)
    out[:, 12] = m3 / m2 ** 1.5
    out[:, 13] = m4 / (m2 * m2)
    out[:, 18] = m3
    out[:, 19] = m4
    # RMS-based factors
    rms = np.sqrt(m2 + mean * mean)  # (1/N)Σx² = m2 + x̄², a sum of non-negative terms: no cancellation
    absmax = np.maximum(np.abs(mx), np.abs(mn))
    np.abs(x, out=w)
    mabs = w.mean(axis=1)
    np.sqrt(w, out=w)
    msqrt = w.mean(axis=1)
    out[:, 11] = absmax / rms
    out[:, 14] = rms / mabs
    out[:, 15] = mx / rms
    out[:, 16] = absmax / (msqrt * msqrt)
    out[:, 17] = absmax / mabs
    out[:, 20] = rms
    # F22: energy operator x(n)² − x(n−1)x(n+1), circular, then its kurtosis
    np.multiply(x, x, out=w)
    np.multiply(x[:, :-2], x[:, 2:], out=w2[:, 1:-1])
    w[:, 1:-1] -= w2[:, 1:-1]
    w[:, 0] -= x[:, -1] * x[:, 1]
    w[:, -1] -= x[:, -2] * x[:, 0]
    w -= w.mean(axis=1, keepdims=True)
    np.multiply(w, w, out=w)
    t2 = w.mean(axis=1)
    out[:, 21] = (np.einsum("ij,ij->i", w, w) / n) / (t2 * t2)
    # F23–F26: one-sided amplitude spectrum, f in Hz
    k = n // 2 + 1
    z = _WS.get("rfft", (n_rows, k), complex)
    np.fft.rfft(x, axis=1, out=z)
    amp = one_sided_scale(z, n, _WS.get("amp", (n_rows, k)))
    f = np.arange(k, dtype=float) * (fs / n)
    sa = amp.sum(axis=1)
    fc = (amp @ f) / sa
    f2 = (amp @ (f * f)) / sa
    out[:, 22] = sa / k
    out[:, 23] = fc
    out[:, 24] = np.sqrt(f2)
    # Σ(f − F24)²X / ΣX expanded as F25² − F24²; rounding leaves |error| ≲ 4ε·F25², clipped at 0
    out[:, 25] = np.sqrt(np.maximum(f2 - fc * fc, 0.0))
    # envelope moments (NB4) for the rows asked, reusing the forward transform
    e = _envelope_from_rfft(x[env_rows], z[env_rows])
    n_env = e.shape[0]
    env_m2, _, _, env_m4, _, _ = _central_moments(e, e.mean(axis=1), w[:n_env], w2[:n_env], slice(0, 0))
    return _Block(ind=out, m2=m2, m4=m4, m6=m6, m8=m8, env_m2=env_m2, env_m4=env_m4)


def _indicators_rows(x: NDArray, fs: float, trim: float) -> NDArray:
    """F1–F26 of each row of ``x``: array (n_rows, 26)."""
    return _block(x, fs, trim).ind


def _central_moments_rows(a: NDArray, orders: tuple[int, ...]) -> dict[int, NDArray]:
    """Central moments (1/N) of each row for the even ``orders`` (subset of 2, 4, 6, 8), by :func:`_central_moments`."""
    w, w2 = np.empty_like(a), np.empty_like(a)
    m2, _, _, m4, m6, m8 = _central_moments(a, a.mean(axis=1), w, w2, slice(None) if max(orders) > 4 else slice(0, 0))
    return {2: m2, 4: m4, 6: m6, 8: m8}


# --------------------------------------------------------------------------------------------------
# public functions
# --------------------------------------------------------------------------------------------------
def signal_indicators(x: ArrayLike, fs: float, trim_proportion: float = TRIM_PROPORTION) -> NDArray[np.float64]:
    """Indicators F1–F26 of docs/model.md §7 (paper Table 3) for one signal or a stack of signals.

    Parameters
    ----------
    x
        One signal (1-D) or one signal per row (2-D); finite, at least 3 samples.
    fs
        Sampling rate [Hz] for the spectral indicators F23–F26 (> 0). For an angle-domain record use the
        equivalent rate :attr:`gearviz.signals.SignalSet.fs`.
    trim_proportion
        Proportion cut from each tail for F6, in ``[0, 0.5)`` (default 0.05: 10 % in total).

    Returns
    -------
    ndarray
        Shape (26,) for 1-D input, (n_rows, 26) for 2-D; column ``i`` is F(i+1), definitions in the module
        docstring. Entries may be non-finite (e.g. F5 on a zero-mean signal).
    """
    fs = _check_fs(fs)
    trim = _check_trim(trim_proportion)
    one = np.ndim(x) == 1
    a = _as_batch("x", x)
    with np.errstate(all="ignore"):
        out = _indicators_rows(a, fs, trim)
    return out[0] if one else out


def normalized_moment(x: ArrayLike, order: int, healthy: ArrayLike | None = None) -> float:
    """Normalised central moment ``m_p(x) / m_2(x′)^(p/2)`` (docs/model.md §7, F27–F36).

    Parameters
    ----------
    x
        The signal (1-D, finite, ≥ 3 samples).
    order
        Moment order ``p``: 4 (NA4, FM4, NB4), 6 (M6A) or 8 (M8A).
    healthy
        ``x′``: the healthy record whose variance normalises the starred metrics; ``None`` uses ``x`` itself.

    Returns
    -------
    float
        E.g. ``normalized_moment(res, 4)`` is NA4 and ``normalized_moment(res, 4, healthy_res)`` NA4*;
        ``normalized_moment(envelope(fsb), 4)`` is NB4. NaN for a constant reference signal.
    """
    if isinstance(order, bool) or order not in (4, 6, 8):
        raise InputError("order", f"must be 4, 6 or 8, got {order!r}")
    a = _as_batch("x", x)
    ref = a if healthy is None else _as_batch("healthy", healthy)
    if a.shape[0] != 1 or ref.shape[0] != 1:
        raise InputError("x", "must be a single 1-D signal")
    with np.errstate(all="ignore"):
        mp = _central_moments_rows(a, (order,))[order]
        m2 = _central_moments_rows(ref, (2,))[2]
        return float(mp[0] / m2[0] ** (order // 2))


def envelope_batch(b: ArrayLike) -> NDArray[np.float64]:
    """Envelope ``|b + jH(b)|`` along the last axis (as :func:`gearviz.signals.envelope`), 1-D or 2-D."""
    one = np.ndim(b) == 1
    e = envelope(_as_batch("b", b))
    return e[0] if one else e


def gear_metrics(current: Mapping[str, ArrayLike], healthy: Mapping[str, ArrayLike] | None = None
                 ) -> NDArray[np.float64]:
    """Gear metrics F27–F36 of docs/model.md §7 for one condition.

    Parameters
    ----------
    current
        Mapping with at least ``"res"``, ``"diff"``, ``"fsb"`` (1-D, finite).
    healthy
        The healthy record M′ of the same signal type and settings (same keys); ``None``: ``current``
        itself, so that every starred metric equals its unstarred one.

    Returns
    -------
    ndarray
        Shape (10,): NA4, NA4*, FM4, FM4*, M6A, M6A*, M8A, M8A*, NB4, NB4* (F27 … F36).
    """
    healthy = current if healthy is None else healthy
    cur = {k: _as_batch(f"current[{k!r}]", _get(current, k, "current")) for k in ("res", "diff", "fsb")}
    hea = {k: _as_batch(f"healthy[{k!r}]", _get(healthy, k, "healthy")) for k in ("res", "diff", "fsb")}
    for name, group in (("current", cur), ("healthy", hea)):
        for k, a in group.items():
            if a.shape[0] != 1:
                raise InputError(f"{name}[{k!r}]", "must be 1-D")
    with np.errstate(all="ignore"):
        env_c = envelope(cur["fsb"])
        env_h = envelope(hea["fsb"])
        mr, mrh = _central_moments_rows(cur["res"], (4,)), _central_moments_rows(hea["res"], (2,))
        md, mdh = _central_moments_rows(cur["diff"], (4, 6, 8)), _central_moments_rows(hea["diff"], (2,))
        me, meh = _central_moments_rows(env_c, (4,)), _central_moments_rows(env_h, (2,))
        r2h, d2h, e2h = mrh[2][0], mdh[2][0], meh[2][0]
        return np.array([
            mr[4][0] / mr[2][0] ** 2, mr[4][0] / r2h ** 2,
            md[4][0] / md[2][0] ** 2, md[4][0] / d2h ** 2,
            md[6][0] / md[2][0] ** 3, md[6][0] / d2h ** 3,
            md[8][0] / md[2][0] ** 4, md[8][0] / d2h ** 4,
            me[4][0] / me[2][0] ** 2, me[4][0] / e2h ** 2,
        ])


def _get(m: Mapping[str, ArrayLike], key: str, field: str) -> ArrayLike:
    try:
        return m[key]
    except (KeyError, TypeError):
        raise InputError(field, f"needs the signal {key!r} (keys 'raw', 'res', 'diff', 'fsb')") from None


def feature_matrix(signal_sets: Sequence[Mapping[str, ArrayLike]], fs: float, healthy_index: int = 0,
                   trim_proportion: float = TRIM_PROPORTION) -> NDArray[np.float64]:
    """All 114 features of docs/model.md §7 for several health conditions at once.

    Parameters
    ----------
    signal_sets
        One mapping per condition with keys ``"raw"``, ``"res"``, ``"diff"``, ``"fsb"`` (1-D finite arrays,
        ≥ 3 samples), e.g. :class:`gearviz.signals.SignalSet` objects.
    fs
        Sampling rate [Hz] for F23–F26 (the equivalent rate of the angle grid, ``SignalSet.fs``).
    healthy_index
        Condition used as the healthy record M′ for the starred metrics F28, F30, F32, F34, F36.
    trim_proportion
        F6's proportion cut from each tail, in ``[0, 0.5)``.

    Returns
    -------
    ndarray
        Shape (114, n_conditions), rows in the order of :data:`FEATURE_NAMES`. Entries may be non-finite.

    Notes
    -----
    Signals of equal length are stacked and every indicator is computed over all of them in one
    vectorised pass (one sort, one ``rfft``, one Hilbert transform per group).
    """
    fs = _check_fs(fs)
    trim = _check_trim(trim_proportion)
    if isinstance(signal_sets, Mapping) or not isinstance(signal_sets, Sequence) or len(signal_sets) == 0:
        raise InputError("signal_sets", "must be a non-empty sequence of mappings (one per condition)")
    n_cond = len(signal_sets)
    if isinstance(healthy_index, bool) or not isinstance(healthy_index, numbers.Integral) \
            or not 0 <= healthy_index < n_cond:
        raise InputError("healthy_index", f"must be an integer in [0, {n_cond - 1}], got {healthy_index!r}")
    hi = int(healthy_index)

    # validate, then group the (condition, signal) pairs by length: one vectorised pass per group
    groups: dict[int, list[tuple[int, int, NDArray]]] = {}
    for c, cond in enumerate(signal_sets):
        for j, key in enumerate(SIGNAL_KEYS):
            field = f"signal_sets[{c}][{key!r}]"
            a = _as_batch(field, _get(cond, key, f"signal_sets[{c}]"))
            if a.shape[0] != 1:
                raise InputError(field, "must be 1-D")
            groups.setdefault(a.shape[1], []).append((c, j, a[0]))

    out = np.empty((len(FEATURE_NAMES), n_cond))
    m2, m4, m6, m8 = (np.empty((4, n_cond)) for _ in range(4))  # [signal, condition]
    e2, e4 = np.empty(n_cond), np.empty(n_cond)
    with np.errstate(all="ignore"):
        for n, items in groups.items():
            items.sort(key=lambda it: (it[1], it[0]))  # rows grouped by signal: DIFF and FSB rows contiguous
            x = _WS.get("stack", (len(items), n))
            for r, (_, _, a) in enumerate(items):
                x[r] = a
            js = [j for _, j, _ in items]
            high = slice(js.index(2), len(js) - js[::-1].index(2)) if 2 in js else slice(0, 0)
            env = slice(js.index(3), len(js)) if 3 in js else slice(0, 0)
            blk = _block(x, fs, trim, high, env)
            for r, (c, j, _) in enumerate(items):
                out[26 * j:26 * (j + 1), c] = blk.ind[r]
                m2[j, c], m4[j, c] = blk.m2[r], blk.m4[r]
                if j == 2:
                    m6[j, c], m8[j, c] = blk.m6[r - high.start], blk.m8[r - high.start]
                elif j == 3:
                    e2[c], e4[c] = blk.env_m2[r - env.start], blk.env_m4[r - env.start]
        r2, d2 = m2[1], m2[2]
        out[104] = m4[1] / r2 ** 2           # F27 NA4 (RES)
        out[105] = m4[1] / r2[hi] ** 2       # F28 NA4*
        out[106] = m4[2] / d2 ** 2           # F29 FM4 (DIFF)
        out[107] = m4[2] / d2[hi] ** 2       # F30 FM4*
        out[108] = m6[2] / d2 ** 3           # F31 M6A
        out[109] = m6[2] / d2[hi] ** 3       # F32 M6A*
        out[110] = m8[2] / d2 ** 4           # F33 M8A
        out[111] = m8[2] / d2[hi] ** 4       # F34 M8A*
        out[112] = e4 / e2 ** 2              # F35 NB4 (FSB envelope)
        out[113] = e4 / e2[hi] ** 2          # F36 NB4*
    return out
