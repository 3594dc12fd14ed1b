"""Computed order tracking of a measured record, then the model's own decomposition and features.

Steps (``docs/measured.md`` explains the choices):

1. **Shaft angle.** From a tachometer: the rising edges of its pulse train (:func:`pulse_times`: a Schmitt
   trigger at 1/3 and 2/3 of the channel's range, the edge time interpolated linearly where the signal
   crosses half of it), checked (:func:`check_pulses`: no missing or extra pulse, no interval more than
   :data:`JITTER_TOLERANCE` off the mean of its neighbours), pulse ``k`` at angle ``2π·k/N``, and the angle
   between pulses by monotone cubic interpolation (``scipy.interpolate.PchipInterpolator``). Or a
   constant shaft speed, or a stored angle channel (``gearviz simulate`` records).
2. **Whole revolutions.** The record is cut to the whole revolutions from the first pulse (``n_rev =
   (pulses − 1) // N``; at least :data:`MIN_REVOLUTIONS`), and the sampling rate is checked against the
   analysed mesh harmonics at the fastest revolution.
3. **Resampling and decomposition** with :func:`gearviz.signals.order_resample` and
   :func:`gearviz.signals.decompose`, optionally after a time-synchronous average over the revolutions;
   the result is a :class:`gearviz.signals.SignalSet` like the model's, so
   :func:`gearviz.features.feature_matrix` gives the same 114 features.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from .errors import InputError, check_range
from .features import feature_matrix
from .measured import Record
from .signals import SignalSet, decompose, order_resample

__all__ = ["JITTER_TOLERANCE", "MIN_REVOLUTIONS", "DEFAULT_HARMONICS", "Tracking", "pulse_times", "check_pulses",
           "track_pulses", "track_constant", "track_angle", "order_signals", "record_features", "analyse"]

#: Largest accepted deviation of a tachometer interval from the mean of its two neighbours, relative.
JITTER_TOLERANCE: float = 0.05
#: A tachometer interval longer than :data:`MISSING_RATIO` × the local median is a missing pulse, one shorter
#: than :data:`EXTRA_RATIO` × it an extra one.
MISSING_RATIO: float = 1.5
EXTRA_RATIO: float = 0.6
#: Fewest whole revolutions analysed.
MIN_REVOLUTIONS: int = 2
#: Mesh harmonics the sampling rate must resolve (with their sidebands), as the model's ``max_harmonic``.
DEFAULT_HARMONICS: int = 5

_TWO_PI = 2.0 * math.pi
Where = Callable[[int], str]


def _default_where(i: int) -> str:
    return f"sample {i}"


@dataclass(frozen=True, eq=False)
class Tracking:
    """The shaft angle of the samples kept for the analysis.

    Attributes
    ----------
    start, stop
        The kept samples are ``record[start:stop]``.
    t, theta
        Their times [s] and shaft angles [rad]; ``theta`` increases and covers ``n_rev`` revolutions from
        ``theta[0]``.
    n_rev
        Whole revolutions kept.
    shaft_freq
        Mean shaft speed over them [Hz]; ``speed_min``, ``speed_max`` the slowest and fastest revolution.
    method
        ``"tachometer"``, ``"constant speed"`` or ``"angle channel"``.
    pulses
        The tachometer's rising-edge times [s] (empty otherwise).
    """

    start: int
    stop: int
    t: NDArray[np.float64]
    theta: NDArray[np.float64]
    n_rev: int
    shaft_freq: float
    speed_min: float
    speed_max: float
    method: str
    pulses: NDArray[np.float64]


# --------------------------------------------------------------------------------------------------
# tachometer
# --------------------------------------------------------------------------------------------------
def pulse_times(t: ArrayLike, x: ArrayLike, field: str = "tach") -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Rising-edge times of a pulse train and the sample index just before each edge.

    A sample at or above 2/3 of the channel's range (from its minimum) is high, one at or below 1/3 low,
    anything between keeps the previous state (hysteresis: noise below 1/6 of the range makes no edge).
    At each low → high change the edge time is where the signal crosses half the range, interpolated
    linearly between the two samples around that crossing: sub-sample accurate when the edge spans at
    least two samples, within a sample for a square edge.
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
    return tt[k] + frac * (tt[k + 1] - tt[k]), k.astype(np.int64)


def check_pulses(times: NDArray[np.float64], index: NDArray[np.int64], pulses_per_rev: int, field: str = "tach",
                 where: Where = _default_where, tolerance: float = JITTER_TOLERANCE) -> None:
    """Refuse a pulse train with missing or extra pulses or with jitter beyond ``tolerance``.

    Pulses are taken as equally spaced in angle (``N`` per revolution). An interval longer than
    :data:`MISSING_RATIO` × the median of the five intervals around it is a missing pulse, one shorter than
    :data:`EXTRA_RATIO` × that median an extra pulse; otherwise an interval may differ from the mean of its
    two neighbours by at most ``tolerance`` of itself (a speed changing linearly passes exactly; a speed
    change of ``ε`` per interval² is a deviation ``ε``). The message names the row of the pulse.
    """
    need = MIN_REVOLUTIONS * pulses_per_rev + 1
    if times.size < need:
        raise InputError(field, f"{times.size} pulse{'s' if times.size != 1 else ''} found; {MIN_REVOLUTIONS} whole "
                                f"revolutions at {pulses_per_rev} pulse(s) per revolution need at least {need}")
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
    if n >= 3:
        ref = np.empty(n)
        ref[1:-1] = 0.5 * (d[:-2] + d[2:])
        ref[0], ref[-1] = 2.0 * d[1] - d[2], 2.0 * d[-2] - d[-3]  # ends: linear extrapolation
        dev = np.abs(d - ref) / d
        i = int(np.argmax(dev))
        if dev[i] > tolerance:
            raise InputError(field, f"{where(int(index[i + 1]))}: tachometer jitter: the interval ending at "
                                    f"{times[i + 1]:.6g} s differs by {100 * dev[i]:.1f} % from its neighbours' "
                                    f"(tolerance {100 * tolerance:g} %)")


def _cut(t: NDArray, theta_of: Callable[[NDArray], NDArray], start: int, theta_end_max: float, method: str,
         field: str, pulses: NDArray) -> Tracking:
    """Keep the samples from ``start`` over the whole revolutions that end at or before ``theta_end_max``."""
    theta_all = theta_of(t[start:])
    th0 = float(theta_all[0])
    n_rev = int(math.floor((theta_end_max - th0) / _TWO_PI + 1e-9))
    if n_rev < MIN_REVOLUTIONS:
        raise InputError(field, f"the record holds {max(0.0, (theta_end_max - th0) / _TWO_PI):.3g} whole "
                                f"revolutions; at least {MIN_REVOLUTIONS} are needed")
    stop = start + int(np.searchsorted(theta_all, th0 + _TWO_PI * n_rev - 1e-9 * _TWO_PI * n_rev, side="left"))
    theta = theta_all[: stop - start]
    tt = t[start:stop]
    # revolution boundaries in time (interpolated between samples), for the mean speed and its range
    targets = th0 + _TWO_PI * np.arange(n_rev + 1)
    ts = t[start:]
    times = np.interp(targets, theta_all, ts)
    beyond = targets > theta_all[-1]            # less than a sample past the last one: extrapolate linearly
    if np.any(beyond) and theta_all.size > 1:
        slope = (ts[-1] - ts[-2]) / (theta_all[-1] - theta_all[-2])
        times[beyond] = ts[-1] + (targets[beyond] - theta_all[-1]) * slope
    rev_s = np.diff(times)
    f_mean = n_rev / float(rev_s.sum())
    return Tracking(start=start, stop=stop, t=tt, theta=theta, n_rev=n_rev, shaft_freq=f_mean,
                    speed_min=float(1.0 / rev_s.max()), speed_max=float(1.0 / rev_s.min()), method=method, pulses=pulses)


def track_pulses(t: ArrayLike, tach: ArrayLike, pulses_per_rev: int = 1, field: str = "tach",
                 where: Where = _default_where, tolerance: float = JITTER_TOLERANCE) -> Tracking:
    """Shaft angle from a tachometer pulse train (``N`` = ``pulses_per_rev`` rising edges per revolution).

    The edges (:func:`pulse_times`) are checked (:func:`check_pulses`); pulse ``k`` is at ``2π·k/N`` and the
    angle between pulses is the monotone cubic (PCHIP) interpolant of angle against time. The analysis
    starts at the last sample at or before the first pulse (extrapolated by less than a sample) and keeps
    ``(pulses − 1) // N`` whole revolutions, all inside the pulses.
    """
    if isinstance(pulses_per_rev, bool) or not float(pulses_per_rev).is_integer() or not 1 <= pulses_per_rev <= 10000:
        raise InputError("pulses_per_rev", f"must be a whole number in [1, 10000], got {pulses_per_rev!r}")
    n_ppr = int(pulses_per_rev)
    tt = np.asarray(t, dtype=float)
    times, index = pulse_times(tt, tach, field)
    check_pulses(times, index, n_ppr, field, where, tolerance)
    angle = _TWO_PI * np.arange(times.size) / n_ppr
    interp = PchipInterpolator(times, angle, extrapolate=True)
    start = int(index[0])
    return _cut(tt, interp, start, float(angle[-1]), "tachometer", field, times)


def track_constant(t: ArrayLike, shaft_hz: float, field: str = "shaft_hz") -> Tracking:
    """Shaft angle ``2π·f·(t − t0)`` for a constant shaft speed ``f`` [Hz] (no tachometer).

    ``field`` names the record in the error for a record shorter than :data:`MIN_REVOLUTIONS`.
    """
    f = check_range("shaft_hz", shaft_hz, 0.0, 1e5, lo_open=True, unit=" Hz")
    tt = np.asarray(t, dtype=float)
    step = _TWO_PI * f * float(np.median(np.diff(tt)))
    return _cut(tt, lambda s: _TWO_PI * f * (s - tt[0]), 0, _TWO_PI * f * float(tt[-1] - tt[0]) + step,
                "constant speed", field, np.empty(0))


def track_angle(t: ArrayLike, angle: ArrayLike, field: str = "angle") -> Tracking:
    """A stored shaft angle [rad] per sample (as ``gearviz simulate`` writes it), strictly increasing."""
    tt = np.asarray(t, dtype=float)
    th = np.asarray(angle, dtype=float)
    steps = np.diff(th)
    bad = np.flatnonzero(~(steps > 0))
    if bad.size:
        raise InputError(field, f"sample {int(bad[0]) + 1}: the angle does not increase")
    step = float(np.median(steps))
    return _cut(tt, lambda s: th, 0, float(th[-1]) + step, "angle channel", field, np.empty(0))


# --------------------------------------------------------------------------------------------------
# signals and features
# --------------------------------------------------------------------------------------------------
def check_sampling(tr: Tracking, Z1: int, harmonics: int = DEFAULT_HARMONICS, sideband_orders: int = 1,
                   field: str = "fs", where: Where = _default_where) -> None:
    """Refuse a record whose fastest revolution has too few samples for mesh harmonic ``harmonics`` of ``Z1``."""
    order = Z1 * harmonics + sideband_orders
    b = np.searchsorted(tr.theta, tr.theta[0] + _TWO_PI * np.arange(tr.n_rev + 1))
    b[-1] = tr.theta.size
    per_rev = np.diff(b)
    i = int(np.argmin(per_rev))
    if per_rev[i] <= 2 * order:
        fs = (tr.t.size - 1) / float(tr.t[-1] - tr.t[0])
        raise InputError(field, f"{where(tr.start + int(b[i]))}: revolution {i + 1} has {per_rev[i]} samples; mesh "
                                f"harmonic {harmonics} of Z1 = {Z1} with its sidebands (shaft order {order}) needs more "
                                f"than {2 * order} (at {tr.speed_max:.4g} Hz, fs > {2 * order * tr.speed_max:.4g} Hz; "
                                f"this record: {fs:.6g} Hz)")


def order_signals(y: ArrayLike, tr: Tracking, Z1: int = 19, *, tsa: bool = False, n_harmonics: int | None = None,
                  sideband_orders: int = 1, points_per_rev: int | None = None) -> SignalSet:
    """RAW/RES/DIFF/FSB of a measured channel on the uniform angle grid of ``tr`` (optionally averaged).

    ``y`` is the whole channel (the samples ``tr.start:tr.stop`` are used). Its mean is removed, it is
    resampled onto ``points_per_rev`` (default: the mean samples per revolution, raised to a 5-smooth FFT
    length) points per revolution by :func:`gearviz.signals.order_resample`, averaged over the
    revolutions when ``tsa`` (then one revolution is decomposed) and split by
    :func:`gearviz.signals.decompose`. The equivalent sampling rate is ``points_per_rev × mean shaft speed``.
    """
    yy = np.asarray(y, dtype=float)[tr.start:tr.stop]
    offset = float(yy.mean())
    y0 = yy - offset
    if points_per_rev is None:
        points_per_rev = scipy.fft.next_fast_len(max(8, int(math.ceil(yy.size / tr.n_rev))), real=True)
    angle, y_ang = order_resample(tr.theta, y0, tr.n_rev, points_per_rev)
    n_rev = tr.n_rev
    if tsa:
        y_ang = y_ang.reshape(tr.n_rev, points_per_rev).mean(axis=0)
        angle = angle[:points_per_rev]
        n_rev = 1
    dec = decompose(y_ang, n_rev, Z1, n_harmonics, sideband_orders)
    fs_eq = points_per_rev * tr.shaft_freq
    time = tr.t[0] + np.arange(angle.size, dtype=float) / fs_eq
    for a in (angle, time, y0):
        a.setflags(write=False)
    return SignalSet(angle=angle, time=time, fs=fs_eq, decomposition=dec, y_time=y0, t=tr.t, offset=offset,
                     shaft_freq=tr.shaft_freq, mesh_freq=dec.Z1 * tr.shaft_freq, n_rev=n_rev, Z1=dec.Z1,
                     snr_db=None, seed=0)


def record_features(signals: SignalSet, reference: SignalSet | None = None) -> NDArray[np.float64]:
    """The 114 features (``FEATURE_NAMES`` order) of one record; the starred metrics normalised by
    ``reference`` (a healthy record processed the same way), else by the record itself."""
    if reference is None:
        return feature_matrix([signals], signals.fs, healthy_index=0)[:, 0]
    return feature_matrix([reference, signals], signals.fs, healthy_index=0)[:, 1]


@dataclass(frozen=True, eq=False)
class Analysis:
    """One measured channel, order-tracked and decomposed."""

    record: Record
    channel: str
    tracking: Tracking
    signals: SignalSet
    tsa: bool


def analyse(record: Record, channel: str, *, tach: str | None = None, pulses_per_rev: int = 1,
            shaft_hz: float | None = None, angle: str | None = None, Z1: int = 19, tsa: bool = False,
            harmonics: int = DEFAULT_HARMONICS, sideband_orders: int = 1, order_tracking: bool = True,
            tolerance: float = JITTER_TOLERANCE, points_per_rev: int | None = None) -> Analysis:
    """Order-track ``channel`` of ``record`` and decompose it (module docstring).

    Exactly one angle source: ``tach`` (with ``pulses_per_rev``), ``shaft_hz``, or ``angle`` (a channel of
    shaft angles in rad). ``order_tracking=False`` (for comparisons only) replaces the tachometer's angle by
    the constant mean speed its pulses give. ``points_per_rev``: the angle grid (default: the mean samples
    per revolution, see :func:`order_signals`).
    """
    y = record.channel(channel)
    where = record.where
    sources = [s for s in (tach, shaft_hz, angle) if s is not None]
    if len(sources) != 1:
        raise InputError("tach", "give one angle source: a tachometer channel (--tach NAME --pulses-per-rev N) "
                                 "or a constant shaft speed (--shaft-hz F)")
    if tach is not None:
        tr = track_pulses(record.t, record.channel(tach), pulses_per_rev, record.field_of(tach), where, tolerance)
        if not order_tracking:
            f_mean = (tr.pulses.size - 1) / pulses_per_rev / float(tr.pulses[-1] - tr.pulses[0])
            tr = track_constant(record.t, f_mean, record.name)
    elif shaft_hz is not None:
        tr = track_constant(record.t, shaft_hz, record.name)
    else:
        tr = track_angle(record.t, record.channel(angle), record.field_of(angle))
    time_field = record.field_of("t") if record.time_from_file else f"{record.name}, fs"
    check_sampling(tr, Z1, harmonics, sideband_orders, time_field, where)
    return Analysis(record=record, channel=channel, tracking=tr,
                    signals=order_signals(y, tr, Z1, tsa=tsa, sideband_orders=sideband_orders,
                                          points_per_rev=points_per_rev), tsa=tsa)
