"""The shaft angle of a measured record between its references, and the record read at given angles.

Used by :mod:`gearviz.ordertrack` and :mod:`gearviz.meshphase` (docs/measured.md, "Order tracking"):

* :class:`Upsampled` — a uniformly sampled channel between its samples, band-limited: polyphase upsampling by
  :data:`UPSAMPLE` (``scipy.signal.resample_poly`` with a 129-tap Kaiser-windowed FIR, β = 8), then an
  interpolating cubic B-spline on the fine grid. Passband, measured on unit tones: error below 6e-5 up to half
  the Nyquist frequency, 3e-4 at 0.7, 6e-4 at :data:`PASSBAND` = 0.8 of it. Linear or cubic interpolation of
  the raw samples bends the mesh harmonics of a record whose speed varies (the error changes from one
  revolution to the next, so it is not synchronous and leaks into RES and DIFF).
* :class:`AngleMap` — the time at which the shaft reaches an angle, ``t = T(θ − E(θ))``: ``T`` a smooth
  interpolant of the references (a quintic or cubic spline of the pulse times against the pulse angles, with up
  to 8 knots or one knot per revolution, :func:`pulse_map`, or a least-squares spline for tacho-less tracking),
  ``E`` the correction found from a mesh harmonic (:func:`gearviz.meshphase.refine`).
* :func:`desynchronise` — the part of the pulse interpolation's error that repeats every revolution, which a
  mesh harmonic cannot see, estimated on a smooth model of the speed and taken out.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline, make_interp_spline, make_lsq_spline
from scipy.ndimage import map_coordinates, spline_filter1d
from scipy.signal import firwin, resample_poly

__all__ = ["UPSAMPLE", "PASSBAND", "COARSE_PER_REV", "KNOTS_PER_REV", "Upsampled", "AngleMap", "Candidate", "pulse_map",
           "pulse_candidates", "desynchronise"]

#: Polyphase upsampling factor before the cubic interpolation.
UPSAMPLE: int = 4
#: Fraction of the Nyquist frequency passed (error ≤ 6e-5 up to 0.5, 6e-4 at 0.8); the FIR stops (< −80 dB) from 1.2×.
PASSBAND: float = 0.8
_FIR_HALF = 16            # FIR taps per side per phase
_KAISER_BETA = 8.0
_TWO_PI = 2.0 * math.pi


@functools.lru_cache(maxsize=4)
def _fir(up: int) -> NDArray[np.float64]:
    return firwin(2 * _FIR_HALF * up + 1, 1.0 / up, window=("kaiser", _KAISER_BETA))


class Upsampled:
    """A channel sampled at ``t0 + n/fs`` evaluated at any time (module docstring): band-limited interpolation.

    Outside the record the upsampled signal is mirrored (the values within a few samples of either end carry
    the FIR's edge effect; the tracker keeps its angles inside the record).
    """

    def __init__(self, t0: float, fs: float, y: NDArray[np.float64], up: int = UPSAMPLE) -> None:
        self.source = y
        self.t0, self.fs, self.up = float(t0), float(fs), int(up)
        fine = resample_poly(np.asarray(y, dtype=float), up, 1, window=_fir(up), padtype="line")
        self._coef = spline_filter1d(fine, order=3, mode="mirror")

    @classmethod
    def decimated(cls, t0: float, fs: float, y: NDArray[np.float64], down: int) -> Upsampled:
        """The channel low-passed and decimated by ``down`` (the same FIR design: flat up to :data:`PASSBAND` of
        the new Nyquist frequency), then read as :class:`Upsampled`: what the refinement
        needs of a record sampled far faster than its mesh harmonics, at a fraction of the cost."""
        if down <= 1:
            return cls(t0, fs, y)
        low = resample_poly(np.asarray(y, dtype=float), 1, down, window=_fir(down), padtype="line")
        return cls(t0, fs / down, low)

    def __call__(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        pos = (np.asarray(times, dtype=float) - self.t0) * (self.fs * self.up)
        return map_coordinates(self._coef, pos[None, :], order=3, prefilter=False, mode="mirror")


@dataclass(frozen=True)
class AngleMap:
    """``t(θ) = base(θ − E(θ))`` [s] for a shaft angle θ [rad] from the analysis origin.

    ``correction`` is ``E`` on the uniform grid ``span·j/L`` (``j = 0 … L−1``, periodic over ``span``: the
    analysed revolutions), interpolated by a periodic cubic spline; ``None`` for no correction.
    """

    base: Callable[[NDArray], NDArray]
    span: float
    correction: NDArray[np.float64] | None = None

    @functools.cached_property
    def _spline(self) -> CubicSpline | None:
        if self.correction is None:
            return None
        e = self.correction
        x = self.span * np.arange(e.size + 1) / e.size
        return CubicSpline(x, np.append(e, e[0]), bc_type="periodic")

    def shift(self, theta: NDArray) -> NDArray:
        """``E(θ)`` (zero without a correction)."""
        th = np.asarray(theta, dtype=float)
        return np.zeros_like(th) if self._spline is None else self._spline(np.mod(th, self.span))

    def __call__(self, theta: NDArray) -> NDArray:
        th = np.asarray(theta, dtype=float)
        return self.base(th - self.shift(th))

    def on_grid(self, m: int) -> NDArray[np.float64]:
        """``t`` at the ``m`` angles ``span·k/m``, ``k = 0 … m−1``.

        Evaluated exactly on :data:`COARSE_PER_REV` points per revolution and interpolated linearly from there
        (``numpy.interp``, a fifth of the cost of a cubic): the map holds nothing finer than its correction's
        ±(Z1−1)/2 orders and the pulse spline's pieces, so the error, ``h²/8`` times the time's curvature, is
        below 4e-4 of the correction (1e-9 of a revolution's time for the speed's own course).
        """
        n_c = max(16, int(round(self.span / _TWO_PI * COARSE_PER_REV)))
        th = self.span * np.arange(n_c + 1, dtype=float) / n_c
        return np.interp(self.span * np.arange(m, dtype=float) / m, th, self(th))

    def corrected(self, e: NDArray[np.float64]) -> AngleMap:
        """The map after a further correction ``e`` (same grid): ``E'(θ) = e(θ) + E(θ − e(θ))``."""
        x = self.span * np.arange(e.size) / e.size
        total = e + self.shift(x - e) if self.correction is not None else e
        return AngleMap(self.base, self.span, np.asarray(total, dtype=float))


#: Points per revolution at which :meth:`AngleMap.on_grid` evaluates the map exactly.
COARSE_PER_REV: int = 128

#: Pulses per knot of the pulse map: a knot every ``ceil(N/8)`` pulses (at most 8 per revolution).
KNOTS_PER_REV: int = 8


def pulse_map(times: NDArray[np.float64], pulses_per_rev: int, degree: int = 5, knot_every: int | None = None
              ) -> Callable[[NDArray], NDArray]:
    """Time against angle through the pulses, pulse ``k`` at ``2πk/N``: a quintic spline (``degree=5``; cubic
    below six pulses) or a cubic one (``degree=3``).

    ``knot_every=N`` (pulses per knot; ``N`` = a knot every revolution) makes it the least-squares spline with a
    knot every revolution: its uniform B-splines are orthogonal to every integer shaft order (the Fourier
    transform of a B-spline of whole-revolution knots vanishes there), so the pulses' jitter leaves in it no
    pattern that repeats every revolution — the one error a mesh harmonic cannot correct, since it looks like
    the gear's own modulation. It follows only what the speed does over a revolution or more; the refinement
    corrects the rest.

    Up to :data:`KNOTS_PER_REV` pulses per revolution it interpolates them
    (``scipy.interpolate.make_interp_spline``, ``k=5``, not-a-knot ends); time is smooth in angle whatever
    the speed (its derivative is the slowness) and the quintic's error falls as the sixth power of the pulse
    spacing (a ±2 % speed sine over 8 revolutions at one pulse per revolution: 0.011 grid steps r.m.s.,
    0.21 for a cubic). With more pulses it is the least-squares quintic with a knot every ``ceil(N/8)``
    pulses (``make_lsq_spline``): the pulses' jitter is averaged over the knot spacing and what is left of it
    lies below 4 shaft orders, inside the band :func:`refine` corrects (a jitter error at order 30 is
    invisible to a mesh harmonic's ±9-order band). The quintic follows a smooth speed far closer; the cubic
    swings less between jittered pulses (its weights are smaller), which matters when the record's noise keeps
    the refinement from correcting them: :mod:`gearviz.ordertrack` keeps the one whose angle the vibration's
    mesh harmonic agrees with better.
    """
    angle = _TWO_PI * np.arange(times.size) / pulses_per_rev
    step = -(-pulses_per_rev // KNOTS_PER_REV) if knot_every is None else int(knot_every)
    k = degree if times.size > degree else 3
    if step == 1 or times.size < 3 * step + 12:
        return make_interp_spline(angle, times, k=k)
    inner = angle[step:-step:step]
    inner = inner[inner < angle[-1] - 0.5 * step * _TWO_PI / pulses_per_rev]
    knots = np.concatenate([np.full(k + 1, angle[0]), inner, np.full(k + 1, angle[-1])])
    return make_lsq_spline(angle, times, knots, k=k)


def desynchronise(amap: AngleMap, n_rev: int, pulses_per_rev: int, degree: int = 5, per_rev: int = 16,
                  passes: int = 2, knot_every: int | None = None) -> AngleMap:
    """Remove from a refined map the interpolation error of the pulses that repeats every revolution.

    After :func:`refine` the angle is exact but for what repeats every revolution — a mesh harmonic cannot tell
    it from the gear's own phase modulation — and between one-per-revolution pulses the spline's error has such
    a part (its average over the revolutions). That error is set by the smooth course of the speed, which the
    refined map holds: time against angle is fitted by the least-squares quintic with a knot every revolution
    (its uniform B-splines are orthogonal to every integer shaft order, so the fit is blind to what repeats),
    the pulses are placed on that smooth model and interpolated as :func:`pulse_map` does (``degree``,
    ``knot_every``), and the average over the revolutions of that interpolant's error — zero at the pulses — is
    taken out of the map.
    """
    lng = n_rev * per_rev
    th = amap.span * np.arange(lng + 1) / lng
    knots = np.concatenate([np.zeros(6), _TWO_PI * np.arange(1, n_rev), np.full(6, amap.span)])
    pulses = _TWO_PI * np.arange(n_rev * pulses_per_rev + 1) / pulses_per_rev
    out = amap
    for _ in range(passes):   # the smooth model is refitted on the corrected map; the correction applies to amap
        tt = out(th)
        smooth = make_lsq_spline(th, tt, knots, k=5)
        model = pulse_map(smooth(pulses), pulses_per_rev, degree, knot_every)
        err = (model(th) - smooth(th))[:-1].reshape(n_rev, per_rev).mean(axis=0)
        out = amap.corrected(np.tile(err, n_rev) / np.gradient(tt, th)[:-1])
    return out


#: A candidate angle map: its name, the map, and for a pulse map its spline degree and pulses per knot.
Candidate = tuple[str, AngleMap, tuple[int, int | None] | None]


def pulse_candidates(times: NDArray[np.float64], n_ppr: int, span: float) -> list[Candidate]:
    """The pulse maps the tracker chooses from (:func:`pulse_map`): the quintic and the cubic spline with up to 8
    knots per revolution and, with 2 or more pulses per revolution, the same with a knot per revolution (whose
    jitter error has no part repeating every revolution: with a jittered tachometer its angle agrees better with
    the mesh harmonic, and what the refinement leaves of the jitter is several times smaller, docs/measured.md)."""
    shapes: list[tuple[str, int, int | None]] = [("quintic spline", 5, None), ("cubic spline", 3, None)]
    if n_ppr >= 2:
        shapes += [("quintic spline, a knot per revolution", 5, n_ppr), ("cubic spline, a knot per revolution", 3, n_ppr)]
    return [(name, AngleMap(pulse_map(times, n_ppr, k, every), span), (k, every)) for name, k, every in shapes]
