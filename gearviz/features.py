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

import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, check_range
from .feature_kernels import _WS, Column, _block, _central_moments_rows, _indicators_rows
from .signals import SIGNAL_KEYS, SIGNAL_LABELS
from .spectra import envelope

__all__ = [
    "Indicator",
    "INDICATORS",
    "FEATURE_NAMES",
    "SIGNAL_LABELS",
    "TRIM_PROPORTION",
    "feature_index",
    "feature_info",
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
    unit
        Unit of the value for the model's signals, displacements in m (docs/model.md §6–§7): ``"m"``, ``"m²"``,
        ``"m³"``, ``"m⁴"``, ``"Hz"`` or ``"-"`` (dimensionless). A measured record's features are in powers of
        its own unit instead.
    """

    number: int
    key: str
    name: str
    formula: str
    signals: tuple[str, ...]
    unit: str = "-"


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

# unit of F1 … F36 for a signal in m (docs/model.md §7: F7 = m_2, F19 = m_3, F20 = m_4, F24–F26 in Hz; ratios "-")
_UNITS: tuple[str, ...] = (("m",) * 6 + ("m²",) + ("m",) * 4 + ("-",) * 7 + ("m³", "m⁴", "m", "-", "m")
                           + ("Hz",) * 3 + ("-",) * 10)

#: The 36 indicators of docs/model.md §7 (index i is F(i+1)).
INDICATORS: tuple[Indicator, ...] = tuple(
    Indicator(number=i + 1, key=f"F{i + 1}", name=name, formula=formula, signals=sigs, unit=unit)
    for i, ((name, formula, sigs), unit) in enumerate(zip(_META, _UNITS, strict=True))
)

#: The 114 feature names in the fixed row order of :func:`feature_matrix`.
FEATURE_NAMES: tuple[str, ...] = (
    tuple(f"{lab}-F{i}" for lab in _ALL4 for i in range(1, 27))
    + ("RES-F27", "RES-F28")
    + tuple(f"DIFF-F{i}" for i in range(29, 35))
    + ("FSB-F35", "FSB-F36")
)

_NAME_INDEX = {name: i for i, name in enumerate(FEATURE_NAMES)}
#: Rows of F1–F26 of each signal (index of :data:`gearviz.signals.SIGNAL_KEYS`) in :func:`feature_matrix`.
_SIGNAL_ROWS = tuple(slice(_NAME_INDEX[f"{lab}-F1"], _NAME_INDEX[f"{lab}-F26"] + 1) for lab in _ALL4)
_SIGNAL_START = np.array([r.start for r in _SIGNAL_ROWS])
_RES, _DIFF, _FSB = (SIGNAL_KEYS.index(k) for k in ("res", "diff", "fsb"))


def feature_info(name: str) -> tuple[str, Indicator]:
    """The signal label (``"RAW"`` … ``"FSB"``) and the :class:`Indicator` of feature ``name`` (``"DIFF-F29"``
    → ``("DIFF", FM4)``, its name, formula and unit; docs/model.md §7); :class:`InputError` if unknown."""
    feature_index(name)
    signal, key = name.split("-")
    return signal, INDICATORS[int(key[1:]) - 1]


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


def _as_batch(field: str, x: ArrayLike, finite: bool = True) -> NDArray[np.float64]:
    """2-D float array (signals along the last axis, ≥ 3 samples, finite) from 1-D or 2-D input.

    ``finite=False`` leaves out the finiteness check, for a caller that makes it on its results instead.
    """
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, "must be an array of numbers") from None
    if a.ndim not in (1, 2):
        raise InputError(field, f"must be 1-D (one signal) or 2-D (one signal per row), got shape {a.shape}")
    if a.shape[-1] < 3:
        raise InputError(field, f"needs at least 3 samples, got {a.shape[-1]}")
    if finite and not np.all(np.isfinite(a)):
        raise InputError(field, "must contain finite numbers only (no NaN or inf)")
    return np.atleast_2d(a)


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


def _groups(signal_sets: Sequence[Mapping[str, ArrayLike]], finite: bool) -> dict[int, list[tuple[int, int, NDArray]]]:
    """The (condition, signal index, 1-D signal) triples of ``signal_sets`` by signal length, validated
    (finiteness only if ``finite``); :class:`InputError` naming the first bad signal in condition, then signal order."""
    groups: dict[int, list[tuple[int, int, NDArray]]] = {}
    for c, cond in enumerate(signal_sets):
        for j, key in enumerate(SIGNAL_KEYS):
            field = f"signal_sets[{c}][{key!r}]"
            a = _as_batch(field, _get(cond, key, f"signal_sets[{c}]"), finite)
            if a.shape[0] != 1:
                raise InputError(field, "must be 1-D")
            groups.setdefault(a.shape[1], []).append((c, j, a[0]))
    return groups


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

    # validate, then group the (condition, signal) pairs by length: one vectorised pass per group. Finiteness is
    # first checked on each row's mean (a NaN or ±inf makes it non-finite) rather than by a pass of its own; on a
    # non-finite mean (or any bad input) the signals are checked one by one, in order, which raises what the first
    # bad one gets (a mean that overflowed on finite samples passes that check and the results stand).
    try:
        groups = _groups(signal_sets, finite=False)
    except InputError:
        _groups(signal_sets, finite=True)
        raise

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
            high = slice(js.index(_DIFF), len(js) - js[::-1].index(_DIFF)) if _DIFF in js else slice(0, 0)
            env = slice(js.index(_FSB), len(js)) if _FSB in js else slice(0, 0)
            blk = _block(x, fs, trim, high, env, overwrite_x=True)  # x is this call's own stack
            if not np.isfinite(blk.ind[:, Column.MEAN]).all():
                _groups(signal_sets, finite=True)  # raises, naming the first signal that is not finite
            jr, cr = np.array(js), np.array([c for c, _, _ in items])
            out[_SIGNAL_START[jr][:, None] + np.arange(len(Column)), cr[:, None]] = blk.ind
            m2[jr, cr], m4[jr, cr] = blk.m2, blk.m4
            m6[_DIFF, cr[high]], m8[_DIFF, cr[high]] = blk.m6, blk.m8
            e2[cr[env]], e4[cr[env]] = blk.env_m2, blk.env_m4
        r2, r4, d2, d4, d6, d8 = m2[_RES], m4[_RES], m2[_DIFF], m4[_DIFF], m6[_DIFF], m8[_DIFF]
        row = _NAME_INDEX
        out[row["RES-F27"]] = r4 / r2 ** 2           # NA4
        out[row["RES-F28"]] = r4 / r2[hi] ** 2       # NA4*
        out[row["DIFF-F29"]] = d4 / d2 ** 2          # FM4
        out[row["DIFF-F30"]] = d4 / d2[hi] ** 2      # FM4*
        out[row["DIFF-F31"]] = d6 / d2 ** 3          # M6A
        out[row["DIFF-F32"]] = d6 / d2[hi] ** 3      # M6A*
        out[row["DIFF-F33"]] = d8 / d2 ** 4          # M8A
        out[row["DIFF-F34"]] = d8 / d2[hi] ** 4      # M8A*
        out[row["FSB-F35"]] = e4 / e2 ** 2           # NB4 (FSB envelope)
        out[row["FSB-F36"]] = e4 / e2[hi] ** 2       # NB4*
    return out
