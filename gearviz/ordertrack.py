"""Computed order tracking of a measured record, then the model's own decomposition and features.

Steps (``docs/measured.md`` explains the choices and measures them):

1. **Shaft angle.** From a tachometer: the rising edges of its pulse train (:func:`pulse_times`: a Schmitt
   trigger at 1/3 and 2/3 of the channel's range, each edge timed by its area balance), checked
   (:func:`check_pulses`: enough pulses to check, no missing or extra pulse, no pulse more than
   :data:`JITTER_TOLERANCE` of an interval (plus ±1 sample of edge quantisation) off the smooth course of its
   neighbours, no dead tachometer), pulse ``k`` at angle ``2π·k/N``, the time between pulses a quintic or
   cubic spline of time against angle (:func:`gearviz.angle.pulse_map`), **refined from the phase of a mesh
   harmonic** of the vibration when the record allows it (:func:`gearviz.meshphase.refine`; Bonnardot et al.,
   MSSP 19 (2005) 766–785). Or, without a tachometer, from the mesh harmonic alone (:func:`track_mesh`), a
   constant shaft speed, or a stored angle channel (``gearviz simulate`` records).
2. **Whole revolutions.** The analysis starts at the first pulse (angle 0) and keeps ``(pulses − 1) // N``
   whole revolutions (at least :data:`MIN_REVOLUTIONS`); the sampling rate is checked against the analysed
   mesh harmonics at the fastest revolution.
3. **Resampling and decomposition.** The channel is read at the times of a uniform angle grid by band-limited
   interpolation (:class:`gearviz.angle.Upsampled`: polyphase upsampling, then a cubic B-spline) and split by
   :func:`gearviz.signals.decompose`, optionally after a time-synchronous average over the revolutions; the
   result is a :class:`gearviz.signals.SignalSet` like the model's, so :func:`gearviz.features.feature_matrix`
   gives the same 114 features. The tracking reports its own accuracy: the r.m.s. non-synchronous phase of the
   mesh harmonic on the final angle (:attr:`Tracking.phase_rms`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, NDArray

from .angle import PASSBAND, AngleMap, Candidate, Upsampled, desynchronise, pulse_candidates
from .errors import InputError, check_range
from .features import feature_matrix
from .measured import Record
from .meshphase import Refinement, assess, mesh_angle, refine
from .pulses import (
    FS_RANGE,
    JITTER_TOLERANCE,
    MAX_ABS,
    MIN_INTERVALS,
    MIN_REVOLUTIONS,
    Where,
    _default_where,
    check_alive,
    check_pulses,
    check_values,
    pulse_times,
    time_base,
)
from .signals import SignalSet, decompose, order_resample

__all__ = ["JITTER_TOLERANCE", "MIN_REVOLUTIONS", "MIN_INTERVALS", "DEFAULT_HARMONICS", "FS_RANGE", "MAX_ABS",
           "Tracking", "Analysis", "pulse_times", "check_pulses", "track_pulses", "track_constant", "track_angle",
           "track_mesh", "order_signals", "record_features", "analyse"]

_MAX_DOWN = 4            # largest decimation of the record for the refinement
#: Mesh harmonics the sampling rate must resolve (with their sidebands), as the model's ``max_harmonic``.
DEFAULT_HARMONICS: int = 5

_TWO_PI = 2.0 * math.pi
@dataclass(frozen=True, eq=False)
class Tracking:
    """The shaft angle of the samples kept for the analysis.

    Attributes
    ----------
    start, stop
        The kept samples are ``record[start:stop]``.
    t, theta
        Their times [s] and shaft angles [rad]; ``theta`` increases and covers ``n_rev`` revolutions from
        ``theta[0]`` (for a tachometer, angle 0 is the first pulse and ``theta[0] ≤ 0``).
    n_rev
        Whole revolutions kept.
    shaft_freq
        Mean shaft speed over them [Hz]; ``speed_min``, ``speed_max`` the slowest and fastest revolution.
    method
        ``"tachometer"``, ``"mesh phase"`` (tacho-less), ``"constant speed"`` or ``"angle channel"``.
    pulses
        The tachometer's rising-edge times [s] (empty otherwise).
    time_of
        The time at each shaft angle from the analysis origin (``None`` for an angle channel): the grid's
        samples are read there.
    fs, t_first
        The uniform sampling rate [Hz] and the time of sample 0 (NaN when the times are not uniform).
    refinement
        What the mesh-harmonic refinement did (:class:`gearviz.meshphase.Refinement`), ``None`` when not tried.
    z1
        The mesh order used.
    y_angle, points_per_rev
        The refined channel on the angle grid (its mean removed), as the refinement left it, and its points
        per revolution (``None``/0 without a refinement); ``source`` the channel it was read from.
    interpolant
        How the angle between the references was drawn (``"quintic spline"``, ``"cubic spline"``, …).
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
    time_of: AngleMap | None = None
    fs: float = math.nan
    t_first: float = math.nan
    refinement: Refinement | None = None
    z1: int = 0
    y_angle: NDArray[np.float64] | None = field(default=None, repr=False)
    points_per_rev: int = 0
    source: NDArray[np.float64] | None = field(default=None, repr=False)
    interpolant: str = ""

    @property
    def phase_rms(self) -> float:
        """R.m.s. non-synchronous phase of the mesh harmonic used, on the final angle [rad] (NaN: unmeasured)."""
        return math.nan if self.refinement is None else self.refinement.phase_rms

    @property
    def angle_rms(self) -> float:
        """:attr:`phase_rms` as shaft angle [rad]: ``phase_rms / (Z1·h)``."""
        r = self.refinement
        return math.nan if r is None or not r.harmonic else r.phase_rms / (self.z1 * r.harmonic)

    @property
    def mesh_period_pct(self) -> float:
        """:attr:`angle_rms` in per cent of a mesh period ``2π/Z1``."""
        return 100.0 * self.angle_rms * self.z1 / _TWO_PI

    def accuracy_text(self) -> str:
        """One line on how the angle was found and what the mesh harmonic says of its accuracy.

        The residual is the r.m.s. of the harmonic's phase, on the final angle grid, without its integer shaft
        orders (the gear's own modulation); it bounds the non-synchronous angle error the harmonic can see
        (within ±(Z1−1)/2 orders). It cannot see an error that repeats every revolution, nor a constant offset
        (a tachometer's mean jitter)."""
        r = self.refinement
        if r is None:
            return "angle not checked against a mesh harmonic"
        how = (f"{self.interpolant}, " if self.method == "tachometer" else "")
        how += (f"refined from the phase of mesh harmonic {r.harmonic} (order {self.z1 * r.harmonic} ± {r.half_band}, "
               f"{r.snr_db:.0f} dB over the noise)" if r.used else f"not refined ({r.reason})")
        if math.isfinite(r.phase_rms):
            how += (f"; residual non-synchronous phase of mesh harmonic {r.harmonic} {r.phase_rms:.2g} rad r.m.s. = "
                    f"{self.angle_rms * 1e3:.3g} mrad of shaft angle = {self.mesh_period_pct:.3g} % of a mesh period")
            if math.isfinite(r.noise_rms) and r.noise_rms > 0:
                how += f" (the record's noise accounts for {r.noise_rms:.2g} rad)"
        return how


def _build(t: NDArray[np.float64], maps: list[Candidate], n_rev: int, method: str,
           pulses: NDArray[np.float64], fs: float, t_first: float, y: NDArray[np.float64] | None, z1: int,
           harmonics: int, refine_on: bool, points_per_rev: int | None, pulses_per_rev: int = 0) -> Tracking:
    """The :class:`Tracking` of ``n_rev`` whole revolutions from angle 0, refined on ``y`` if given.

    ``maps`` are the candidates (:data:`Candidate`): with ``y`` the one whose mesh harmonic shows the smaller
    non-synchronous phase is kept (:func:`gearviz.angle.pulse_candidates`), then refined (:func:`gearviz.meshphase.refine`)
    and, with tachometer pulses, its synchronous part between the pulses removed
    (:func:`gearviz.angle.desynchronise`, with the kept map's degree and knots)."""
    span = _TWO_PI * n_rev
    name, amap, _ = maps[0]
    t0, t_end = float(amap(np.zeros(1))[0]), float(amap(np.full(1, span))[0])
    start = max(0, int(np.searchsorted(t, t0, side="right")) - 1)
    stop = max(start + 1, int(np.searchsorted(t, t_end, side="left")))
    if points_per_rev is None:
        points_per_rev = scipy.fft.next_fast_len(max(8, int(math.ceil((stop - start) / n_rev))), real=True)
    ref, y_ang = None, None
    if y is not None and math.isfinite(fs):
        yy = np.asarray(y, dtype=float)
        y0 = yy - float(yy[start:stop].mean())
        # the refinement reads only the mesh bands (orders up to Z1·(harmonics + ½)): on a record decimated to
        # keep them inside the passband at the fastest revolution, and a grid as much coarser
        f_max = 1.0 / float(np.min(np.diff(amap(_TWO_PI * np.arange(n_rev + 1)))))
        down = int(min(_MAX_DOWN, max(1, math.floor(PASSBAND * fs / (2.0 * f_max * (z1 * (harmonics + 0.5) + 2))))))
        low = Upsampled.decimated(t_first, fs, y0, down)
        p_low = scipy.fft.next_fast_len(max(8, int(math.ceil(points_per_rev / down))), real=True)
        # the same record, so the same noise in both phases: the smaller one has the smaller tracking error
        looks = [assess(low, AngleMap(mp.base, span), n_rev, p_low, z1, harmonics) for _, mp, _ in maps]
        rms = np.array([a.phase_rms for a in looks])
        best = int(np.nanargmin(rms)) if np.any(np.isfinite(rms)) else 0
        name, amap, shape = maps[best]
        degree, every = shape if shape is not None else (3, None)
        adjust = ((lambda mp: desynchronise(mp, n_rev, pulses_per_rev, degree, knot_every=every))
                  if pulses_per_rev else None)
        amap, _, ref = refine(low, AngleMap(amap.base, span), n_rev, p_low, z1, harmonics, refine_on, looks[best],
                              adjust)
        on_grid = amap.on_grid(n_rev * points_per_rev)
        y_ang = Upsampled(t_first, fs, y0)(on_grid)
        t0, t_end = float(amap(np.zeros(1))[0]), float(amap(np.full(1, span))[0])
        start = max(0, int(np.searchsorted(t, t0, side="right")) - 1)
        stop = max(start + 1, int(np.searchsorted(t, t_end, side="left")))
    m = n_rev * points_per_rev
    grid = span * np.arange(m + 1) / m
    tg = np.append(amap.on_grid(m) if y_ang is None else on_grid, amap(np.full(1, span)))
    tt = t[start:stop]
    slope = (grid[1] - grid[0]) / (tg[1] - tg[0])
    theta = np.where(tt < tg[0], grid[0] + (tt - tg[0]) * slope, np.interp(tt, tg, grid))
    rev_s = np.diff(amap(_TWO_PI * np.arange(n_rev + 1)))
    return Tracking(start=start, stop=stop, t=tt, theta=theta, n_rev=n_rev, shaft_freq=n_rev / float(rev_s.sum()),
                    speed_min=float(1.0 / rev_s.max()), speed_max=float(1.0 / rev_s.min()), method=method,
                    pulses=pulses, time_of=amap, fs=fs, t_first=t_first, refinement=ref, z1=z1,
                    y_angle=y_ang, points_per_rev=points_per_rev if y_ang is not None else 0, interpolant=name,
                    source=y if y_ang is not None else None)


def _revolutions(span_rev: float, field: str) -> int:
    n_rev = int(math.floor(span_rev + 1e-9))
    if n_rev < MIN_REVOLUTIONS:
        raise InputError(field, f"the record holds {max(0.0, span_rev):.3g} whole revolutions; at least "
                                f"{MIN_REVOLUTIONS} are needed")
    return n_rev


def track_pulses(t: ArrayLike, tach: ArrayLike, pulses_per_rev: int = 1, field: str = "tach",
                 where: Where = _default_where, tolerance: float = JITTER_TOLERANCE, *,
                 y: ArrayLike | None = None, Z1: int = 19, refine: bool = True, harmonics: int = DEFAULT_HARMONICS,
                 points_per_rev: int | None = None, time_field: str = "t") -> Tracking:
    """Shaft angle from a tachometer pulse train (``N`` = ``pulses_per_rev`` rising edges per revolution).

    The edges (:func:`pulse_times`) are checked (:func:`check_pulses`, a dead tachometer refused); pulse ``k``
    is at ``2π·k/N``, the time between pulses a quintic spline of time against angle; with the
    vibration channel ``y`` the angle is refined from the phase of its mesh harmonics (``Z1``; ``refine=False``
    only measures the residual). The analysis starts at the first pulse and keeps ``(pulses − 1) // N`` whole
    revolutions, all inside the pulses. ``time_field`` names the times in a sampling-rate error.
    """
    if isinstance(pulses_per_rev, bool) or not float(pulses_per_rev).is_integer() or not 1 <= pulses_per_rev <= 10000:
        raise InputError("pulses_per_rev", f"must be a whole number in [1, 10000], got {pulses_per_rev!r}")
    n_ppr = int(pulses_per_rev)
    tt = np.asarray(t, dtype=float)
    fs, t_first = time_base(tt, time_field)
    times, index = pulse_times(tt, tach, field)
    if times.size >= 2:
        check_alive(times, index, tt, field, where)
    check_pulses(times, index, n_ppr, field, where, tolerance, float(np.median(np.diff(tt))))
    n_rev = _revolutions((times.size - 1) / n_ppr, field)
    yy = None if y is None else np.asarray(y, dtype=float)
    span = _TWO_PI * n_rev
    return _build(tt, pulse_candidates(times, n_ppr, span), n_rev, "tachometer", times, fs, t_first, yy, Z1,
                  harmonics, refine, points_per_rev, n_ppr)


def track_mesh(t: ArrayLike, y: ArrayLike, Z1: int, shaft_hz_guess: float, *, field: str = "shaft_hz",
               harmonics: int = DEFAULT_HARMONICS, points_per_rev: int | None = None, time_field: str = "t"
               ) -> Tracking:
    """Tacho-less: the shaft angle from the vibration's mesh harmonics alone (:func:`gearviz.meshphase.mesh_angle`,
    then :func:`gearviz.meshphase.refine`); ``shaft_hz_guess`` [Hz] within ±25 % of the mean speed.

    Angle 0 is arbitrary (where the trusted part of the band-passed record starts). Speed variations faster
    than about half a shaft order (a cycle in two revolutions) cannot be told from the gear's own once-per-
    revolution modulation and are not followed.
    """
    f = check_range(field, shaft_hz_guess, 0.0, 1e5, lo_open=True, unit=" Hz")
    tt = np.asarray(t, dtype=float)
    fs, t_first = time_base(tt, time_field)
    if not math.isfinite(fs):
        raise InputError(time_field, "tacho-less tracking needs uniformly sampled times (steps equal within 0.1 %)")
    yy = np.asarray(y, dtype=float)
    try:
        base, th_end, _, _ = mesh_angle(t_first, fs, yy, Z1, f)
    except ValueError as e:
        raise InputError(field, f"tacho-less tracking from mesh harmonic 1 of Z1 = {Z1}: {e}") from None
    n_rev = _revolutions(th_end / _TWO_PI, field)
    return _build(tt, [("least-squares spline of the mesh phase", AngleMap(base, _TWO_PI * n_rev), None)], n_rev,
                  "mesh phase", np.empty(0), fs, t_first, yy, Z1, harmonics, True, points_per_rev)


def track_constant(t: ArrayLike, shaft_hz: float, field: str = "shaft_hz", *, time_field: str = "t",
                   y: ArrayLike | None = None, Z1: int = 19, harmonics: int = DEFAULT_HARMONICS,
                   points_per_rev: int | None = None) -> Tracking:
    """Shaft angle ``2π·f·(t − t0)`` for a constant shaft speed ``f`` [Hz] (no tachometer).

    ``field`` names the record in the error for a record shorter than :data:`MIN_REVOLUTIONS`. With the
    vibration ``y`` the mesh harmonic's phase residual is measured (not corrected): a large one says the
    speed was not constant.
    """
    f = check_range("shaft_hz", shaft_hz, 0.0, 1e5, lo_open=True, unit=" Hz")
    tt = np.asarray(t, dtype=float)
    fs, t_first = time_base(tt, time_field)
    step = float(np.median(np.diff(tt)))
    n_rev = _revolutions(f * (float(tt[-1] - tt[0]) + step), field)
    t0 = float(tt[0])
    base = AngleMap(lambda th: t0 + th / (_TWO_PI * f), _TWO_PI * n_rev)
    return _build(tt, [("constant speed", base, None)], n_rev,
                  "constant speed", np.empty(0), fs, t_first, None if y is None else np.asarray(y, dtype=float), Z1,
                  harmonics, False, points_per_rev)


def track_angle(t: ArrayLike, angle: ArrayLike, field: str = "angle") -> Tracking:
    """A stored shaft angle [rad] per sample (as ``gearviz simulate`` writes it), strictly increasing; the
    channel is then resampled by :func:`gearviz.signals.order_resample` (periodic cubic spline of the samples)."""
    tt = np.asarray(t, dtype=float)
    th = np.asarray(angle, dtype=float)
    steps = np.diff(th)
    bad = np.flatnonzero(~(steps > 0))
    if bad.size:
        raise InputError(field, f"sample {int(bad[0]) + 1}: the angle does not increase")
    step = float(np.median(steps))
    th0 = float(th[0])
    n_rev = _revolutions((float(th[-1]) + step - th0) / _TWO_PI, field)
    stop = int(np.searchsorted(th, th0 + _TWO_PI * n_rev * (1 - 1e-9), side="left"))
    slope = (tt[-1] - tt[-2]) / (th[-1] - th[-2])     # past the last sample (less than a step): linearly
    rev_s = np.diff(np.interp(th0 + _TWO_PI * np.arange(n_rev + 1), np.append(th, th[-1] + 2 * step),
                              np.append(tt, tt[-1] + 2 * step * slope)))
    return Tracking(start=0, stop=stop, t=tt[:stop], theta=th[:stop], n_rev=n_rev, shaft_freq=n_rev / float(rev_s.sum()),
                    speed_min=float(1.0 / rev_s.max()), speed_max=float(1.0 / rev_s.min()), method="angle channel",
                    pulses=np.empty(0))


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

    ``y`` is the whole channel. The mean of the samples ``tr.start:tr.stop`` is removed; the channel is read on
    ``points_per_rev`` (default: the mean samples per revolution, raised to a 5-smooth FFT length) points per
    revolution from angle 0, at the times ``tr.time_of`` gives, by band-limited interpolation
    (:class:`gearviz.angle.Upsampled`; the refined record itself when ``tr`` holds it) — or, for an angle
    channel or non-uniform times, by :func:`gearviz.signals.order_resample` — then averaged over the
    revolutions when ``tsa`` (then one revolution is decomposed) and split by :func:`gearviz.signals.decompose`.
    The equivalent sampling rate is ``points_per_rev × mean shaft speed``.
    """
    y_all = np.asarray(y, dtype=float)
    yy = y_all[tr.start:tr.stop]
    offset = float(yy.mean())
    y0 = yy - offset
    if points_per_rev is None:
        points_per_rev = tr.points_per_rev or scipy.fft.next_fast_len(max(8, int(math.ceil(yy.size / tr.n_rev))),
                                                                      real=True)
    if tr.time_of is not None and math.isfinite(tr.fs):
        m = tr.n_rev * points_per_rev
        angle = tr.time_of.span * (np.arange(m, dtype=float) / m)
        if tr.y_angle is not None and tr.points_per_rev == points_per_rev and tr.source is y:
            y_ang = np.array(tr.y_angle)
        else:
            y_ang = Upsampled(tr.t_first, tr.fs, y_all - offset)(tr.time_of.on_grid(m))
    else:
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

    @property
    def accuracy(self) -> str:
        """What the tracking says of its own accuracy (:meth:`Tracking.accuracy_text`)."""
        return self.tracking.accuracy_text()


def analyse(record: Record, channel: str, *, tach: str | None = None, pulses_per_rev: int = 1,
            shaft_hz: float | None = None, angle: str | None = None, Z1: int = 19, tsa: bool = False,
            harmonics: int = DEFAULT_HARMONICS, sideband_orders: int = 1, order_tracking: bool = True,
            tolerance: float = JITTER_TOLERANCE, points_per_rev: int | None = None, tacho_less: bool = False,
            refine: bool = True) -> Analysis:
    """Order-track ``channel`` of ``record`` and decompose it (module docstring).

    Exactly one angle source: ``tach`` (with ``pulses_per_rev``), ``shaft_hz``, or ``angle`` (a channel of
    shaft angles in rad). With ``tacho_less``, ``shaft_hz`` is only a guess (±25 %) and the angle follows the
    mesh harmonics (:func:`track_mesh`). ``refine=False`` keeps the tachometer's spline angle (the mesh
    residual is still reported). ``order_tracking=False`` (for comparisons only) replaces the tachometer's
    angle by the constant mean speed its pulses give. ``points_per_rev``: the angle grid (default: the mean
    samples per revolution, see :func:`order_signals`).
    """
    y = record.channel(channel)
    where = record.where
    sources = [s for s in (tach, shaft_hz, angle) if s is not None]
    if len(sources) != 1:
        raise InputError("tach", "give one angle source: a tachometer channel (--tach NAME --pulses-per-rev N) "
                                 "or a constant shaft speed (--shaft-hz F)")
    if tacho_less and shaft_hz is None:
        raise InputError("--tacho-less", "needs a guess of the shaft speed: give --shaft-hz F (within ±25 %)")
    check_values(y, record.field_of(channel), where)
    time_field = record.field_of("t") if record.time_from_file else f"{record.name}, fs"
    if tach is not None:
        tr = track_pulses(record.t, record.channel(tach), pulses_per_rev, record.field_of(tach), where, tolerance,
                          y=y if order_tracking else None, Z1=Z1, refine=refine, harmonics=harmonics,
                          points_per_rev=points_per_rev, time_field=time_field)
        if not order_tracking:
            f_mean = (tr.pulses.size - 1) / pulses_per_rev / float(tr.pulses[-1] - tr.pulses[0])
            tr = track_constant(record.t, f_mean, record.name, time_field=time_field, y=y, Z1=Z1,
                                harmonics=harmonics, points_per_rev=points_per_rev)
    elif shaft_hz is not None and tacho_less:
        tr = track_mesh(record.t, y, Z1, shaft_hz, field="--shaft-hz", harmonics=harmonics,
                        points_per_rev=points_per_rev, time_field=time_field)
    elif shaft_hz is not None:
        tr = track_constant(record.t, shaft_hz, record.name, time_field=time_field, y=y, Z1=Z1, harmonics=harmonics,
                            points_per_rev=points_per_rev)
    else:
        tr = track_angle(record.t, record.channel(angle), record.field_of(angle))
    check_sampling(tr, Z1, harmonics, sideband_orders, time_field, where)
    return Analysis(record=record, channel=channel, tracking=tr,
                    signals=order_signals(y, tr, Z1, tsa=tsa, sideband_orders=sideband_orders,
                                          points_per_rev=points_per_rev), tsa=tsa)
