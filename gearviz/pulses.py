"""Tachometer pulses — their rising-edge times and the checks that refuse a pulse train the tracker cannot trust
— and the checks of a record's time base and values (used by :mod:`gearviz.ordertrack`; docs/measured.md,
"Order tracking")."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .readers.common import FS_RANGE, MAX_ABS_VALUE

__all__ = ["JITTER_TOLERANCE", "MISSING_RATIO", "EXTRA_RATIO", "MIN_REVOLUTIONS", "MIN_INTERVALS", "DEAD_RATIO",
           "FS_RANGE", "MAX_ABS", "pulse_times", "check_pulses", "check_alive", "time_base", "check_values"]

#: Largest accepted deviation of a tachometer interval from the mean of its two neighbours, relative.
JITTER_TOLERANCE: float = 0.05
#: A tachometer interval longer than :data:`MISSING_RATIO` × the local median is a missing pulse, one shorter
#: than :data:`EXTRA_RATIO` × it an extra one.
MISSING_RATIO: float = 1.5
EXTRA_RATIO: float = 0.6
#: Fewest whole revolutions analysed.
MIN_REVOLUTIONS: int = 2
#: Fewest tachometer intervals: with fewer, a missing pulse cannot be told from a slow revolution, nor jitter
#: from a speed change (the median of two intervals sits between them).
MIN_INTERVALS: int = 3
#: No pulse for longer than this many times the last (first) interval at the record's end (start): the
#: tachometer has stopped (not started).
DEAD_RATIO: float = 3.0

#: Sampling rates accepted [Hz] and the largest magnitude of a sample (the 8th-order moments of the features stay
#: finite): the readers' limits, checked again here for records built in memory.
MAX_ABS: float = MAX_ABS_VALUE
Where = Callable[[int], str]


def _default_where(i: int) -> str:
    return f"sample {i}"



# --------------------------------------------------------------------------------------------------
# tachometer
# --------------------------------------------------------------------------------------------------
def pulse_times(t: ArrayLike, x: ArrayLike, field: str = "tach") -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Rising-edge times of a pulse train and the sample index at or just before each edge.

    A sample at or above 2/3 of the channel's range (from its minimum) is high, one at or below 1/3 low,
    anything between keeps the previous state (hysteresis: noise below 1/6 of the range makes no edge).
    Each low → high change is timed by the **area balance** of the edge: over a window of ``2w`` samples
    around the half-range crossing (``w`` from the channel's own edge length, :func:`_edge_window`), the edge's
    centre is ``t_b − ∫ u dt`` with ``u`` the signal scaled from its low to its high level (the median of the
    low and of the high samples) and the integral by the trapezoidal rule. That is exact for any edge
    symmetric about its centre (a step, a tanh, a filtered square), whatever its phase to the samples, and
    places a perfectly square edge half-way between its two samples (within ±½ sample). Near the record's
    ends (no room for the window) the half-range crossing is interpolated linearly.
    """
    tt = np.asarray(t, dtype=float)
    xx = np.asarray(x, dtype=float)
    lo, hi = float(xx.min()), float(xx.max())
    span = hi - lo
    if not span > 0:
        raise InputError(field, f"the tachometer channel is constant ({lo:g}): no pulses")
    low, high, mid = lo + span / 3.0, lo + 2.0 * span / 3.0, lo + span / 2.0
    state = np.where(xx >= high, 1, np.where(xx <= low, 0, -1)).astype(np.int8)
    known = np.flatnonzero(state >= 0)
    idx = np.zeros(xx.size, dtype=np.int64)
    idx[known] = known
    np.maximum.accumulate(idx, out=idx)
    filled = state[idx]
    filled[: known[0]] = state[known[0]]
    rise = np.flatnonzero((filled[1:] == 1) & (filled[:-1] == 0)) + 1   # first high sample of each pulse
    cross = np.flatnonzero((xx[:-1] < mid) & (xx[1:] >= mid))             # k: x[k] < mid <= x[k+1]
    if rise.size == 0:
        raise InputError(field, "no rising edge found: is this the tachometer channel?")
    k = cross[np.searchsorted(cross, rise - 1, side="right") - 1]
    frac = (mid - xx[k]) / (xx[k + 1] - xx[k])
    times = tt[k] + frac * (tt[k + 1] - tt[k])
    w = _edge_window(xx, state, k, lo, span)
    inside = (k - w + 1 >= 0) & (k + w < xx.size)
    if w and np.any(inside):
        lo_lev, hi_lev = float(np.median(xx[state == 0])), float(np.median(xx[state == 1]))
        j = k[inside, None] + np.arange(-w + 1, w + 1)[None, :]        # 2w samples, k and k+1 in the middle
        u = (xx[j] - lo_lev) / (hi_lev - lo_lev)
        ts = tt[j]
        area = np.sum(0.5 * (u[:, 1:] + u[:, :-1]) * np.diff(ts, axis=1), axis=1)
        times[inside] = ts[:, -1] - area
    index = np.clip(np.searchsorted(tt, times, side="right") - 1, 0, tt.size - 2)
    return times, index.astype(np.int64)


def _edge_window(x: NDArray[np.float64], state: NDArray[np.int8], k: NDArray[np.int64], lo: float, span: float
                 ) -> int:
    """Half-width ``w`` [samples] of the area-balance window: twice the median number of samples an edge spends
    between 5 % and 95 % of the range, plus 2 (a tanh edge of time constant τ is then covered to ±6τ, where
    its tails are below 1e-5), at most a quarter of the shortest high or low run (the window never reaches
    the neighbouring edges); 0 when the pulses are too short for a window of 2."""
    between = (x > lo + 0.05 * span) & (x < lo + 0.95 * span)
    ks = k[: min(k.size, 64)]
    counts = np.array([int(np.sum(between[max(0, i - 32): i + 33])) for i in ks])
    runs = np.diff(np.flatnonzero(np.diff(state[state >= 0].astype(np.int16)) != 0))
    shortest = int(runs.min()) if runs.size else x.size
    w = min(2 * int(np.median(counts)) + 2, shortest // 4)
    return w if w >= 2 else 0


def check_pulses(times: NDArray[np.float64], index: NDArray[np.int64], pulses_per_rev: int, field: str = "tach",
                 where: Where = _default_where, tolerance: float = JITTER_TOLERANCE, sample_step: float = 0.0) -> None:
    """Refuse a pulse train with too few pulses to check, missing or extra pulses, or jitter beyond ``tolerance``.

    Pulses are taken as equally spaced in angle (``N`` per revolution); at least :data:`MIN_INTERVALS`
    intervals are needed to check them (and ``MIN_REVOLUTIONS·N + 1`` pulses for the revolutions). An interval
    longer than :data:`MISSING_RATIO` × the median of the five intervals around it is a missing pulse, one
    shorter than :data:`EXTRA_RATIO` × that median an extra pulse; otherwise each pulse may lie off the smooth
    course of its neighbours (:func:`_pulse_deviation`: a cubic in the pulse number, so any smoothly varying speed
    passes) by at most ``tolerance`` of the local interval plus the edge quantisation: each edge time may be off
    by up to one sample (``sample_step`` [s], a square edge). The message names the row of the pulse.
    """
    need = max(MIN_REVOLUTIONS * pulses_per_rev + 1, MIN_INTERVALS + 1)
    if times.size < need:
        raise InputError(field, f"{times.size} pulse{'s' if times.size != 1 else ''} found; at least {need} are needed: "
                                f"{MIN_REVOLUTIONS} whole revolutions at {pulses_per_rev} pulse(s) per revolution need "
                                f"at least {MIN_REVOLUTIONS * pulses_per_rev + 1}, and checking the pulses for missing or "
                                f"extra ones and jitter needs at least {MIN_INTERVALS} intervals "
                                f"({MIN_INTERVALS + 1} pulses)")
    d = np.diff(times)
    n = d.size
    if n >= 5:  # median of the five intervals around each one (mirrored at the ends)
        med = np.median(sliding_window_view(np.pad(d, 2, mode="reflect"), 5), axis=1)
    else:
        med = np.full(n, np.median(d))
    ratio = d / med
    bad = np.flatnonzero((ratio > MISSING_RATIO) | (ratio < EXTRA_RATIO))
    if bad.size:
        i = int(bad[0])
        what = "missing pulse" if ratio[i] > MISSING_RATIO else "extra pulse"
        raise InputError(field, f"{where(int(index[i + 1]))}: {what}: the interval from the pulse at "
                                f"{times[i]:.6g} s to the one at {times[i + 1]:.6g} s is {ratio[i]:.2f}× the local "
                                f"median interval (allowed {EXTRA_RATIO}–{MISSING_RATIO})")
    dev, slack, local = _pulse_deviation(times, sample_step)
    excess = dev - slack
    if times.size >= 6:   # an end pulse is jitter only if the cubic extrapolation does not explain it either
        t = times
        for i, p in ((0, 4.0 * t[1] - 6.0 * t[2] + 4.0 * t[3] - t[4]), (-1, 4.0 * t[-2] - 6.0 * t[-3] + 4.0 * t[-4] - t[-5])):
            cubic = abs(t[i] - p) / local[i] - 8.0 * sample_step / local[i]
            if cubic < excess[i]:
                excess[i], dev[i], slack[i] = cubic, abs(t[i] - p) / local[i], 8.0 * sample_step / local[i]
    k = int(np.argmax(excess))
    if excess[k] > tolerance:
        raise InputError(field, f"{where(int(index[k]))}: tachometer jitter: the pulse at {times[k]:.6g} s is "
                                f"{100 * dev[k]:.1f} % of an interval ({local[k]:.4g} s) off the smooth course of "
                                f"its neighbours (tolerance {100 * tolerance:g} % plus {100 * slack[k]:.2g} % for ±1 "
                                f"sample of edge quantisation)")


def _pulse_deviation(times: NDArray[np.float64], sample_step: float
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Each pulse's distance from its prediction by its neighbours, relative to the local interval; the slack the
    edge quantisation allows (same unit); the local interval [s].

    Inside, the cubic through the two pulses on either side (``(−t₋₂ + 4t₋₁ + 4t₁ − t₂)/6``, exact while the time
    of the pulses is a cubic in their number); next to the ends the quadratic through the three nearest; at the
    ends a quadratic extrapolation (:func:`check_pulses` also tries the cubic one there, slack 8 samples).
    With every edge time off by ``[0, sample_step)`` the difference is off by at
    most ``(1 + Σ|weights|)/2`` samples (4/3 inside and next to the ends, 4 at them).
    """
    t = times
    n = t.size
    pred = np.empty(n)
    weight = np.empty(n)
    pred[0], pred[-1] = 3.0 * (t[1] - t[2]) + t[3], 3.0 * (t[-2] - t[-3]) + t[-4]
    pred[1], pred[-2] = t[0] / 3.0 + t[2] - t[3] / 3.0, t[-1] / 3.0 + t[-3] - t[-4] / 3.0
    weight[[0, -1]], weight[[1, -2]] = 7.0, 5.0 / 3.0
    if n >= 5:
        pred[2:-2] = (-t[:-4] + 4.0 * t[1:-3] + 4.0 * t[3:-1] - t[4:]) / 6.0
        weight[2:-2] = 10.0 / 6.0
    d = np.diff(t)
    local = np.empty(n)
    local[1:-1] = 0.5 * (d[:-1] + d[1:])
    local[0], local[-1] = d[0], d[-1]
    return np.abs(t - pred) / local, 0.5 * (1.0 + weight) * sample_step / local, local


def check_alive(times: NDArray[np.float64], index: NDArray[np.int64], t: NDArray[np.float64], field: str,
                 where: Where) -> None:
    """Refuse a tachometer that stops (or starts) inside the record: no pulse for more than :data:`DEAD_RATIO`
    × the last (first) interval before the record's end (after its start)."""
    d = np.diff(times)
    tail, head = float(t[-1] - times[-1]), float(times[0] - t[0])
    if tail > DEAD_RATIO * d[-1]:
        raise InputError(field, f"{where(int(index[-1]))}: the tachometer stops at t = {times[-1]:.6g} s: no pulse "
                                f"over the last {tail:.4g} s of the record ({tail / d[-1]:.1f}× the last interval; "
                                f"at most {DEAD_RATIO:g}× is taken as the record's end). Cut the record where the "
                                f"pulses stop")
    if head > DEAD_RATIO * d[0]:
        raise InputError(field, f"{where(int(index[0]))}: the tachometer starts at t = {times[0]:.6g} s: no pulse "
                                f"over the first {head:.4g} s of the record ({head / d[0]:.1f}× the first interval; "
                                f"at most {DEAD_RATIO:g}× is taken as the record's start). Cut the record where the "
                                f"pulses start")


def time_base(t: NDArray[np.float64], field: str) -> tuple[float, float]:
    """``(fs, t_first)`` of uniformly sampled times (within 0.1 % per step), ``(NaN, NaN)`` otherwise; refuses a
    rate outside :data:`FS_RANGE` (``field`` names the time column or the given rate)."""
    n = t.size
    with np.errstate(all="ignore"):
        span = float(t[-1] - t[0])
        fs = (n - 1) / span if span > 0 else math.inf
    if not (math.isfinite(fs) and FS_RANGE[0] <= fs <= FS_RANGE[1]):
        raise InputError(field, f"the sampling rate {fs:.6g} Hz is outside the allowed range [{FS_RANGE[0]:g}, "
                                f"{FS_RANGE[1]:g}] Hz (are the times in seconds?)")
    dt = np.diff(t)
    if np.max(np.abs(dt - 1.0 / fs)) > 1e-3 / fs:
        return math.nan, math.nan
    idx = np.arange(n, dtype=float)
    return fs, float(np.mean(t - idx / fs))


def check_values(y: NDArray[np.float64], field: str, where: Where) -> None:
    """Refuse a channel with a value beyond ±:data:`MAX_ABS` (or NaN), naming its row."""
    big = np.flatnonzero(~(np.abs(y) <= MAX_ABS))
    if big.size:
        i = int(big[0])
        raise InputError(field, f"{where(i)}: {y[i]:.4g} is outside the allowed range [{-MAX_ABS:g}, {MAX_ABS:g}] "
                                "(rescale the channel)")
