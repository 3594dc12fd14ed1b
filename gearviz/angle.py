"""The shaft angle of a measured record between its references, and the record read at given angles.

Used by :mod:`gearviz.ordertrack` (docs/measured.md, "Accuracy of the angle"):

* :class:`Upsampled` — a uniformly sampled channel between its samples, band-limited: polyphase upsampling by
  :data:`UPSAMPLE` (``scipy.signal.resample_poly`` with a 129-tap Kaiser-windowed FIR, β = 8), then an
  interpolating cubic B-spline on the fine grid. Passband, measured on unit tones: error below 6e-5 up to half
  the Nyquist frequency, 3e-4 at 0.7, 6e-4 at :data:`PASSBAND` = 0.8 of it
  (``scipy.ndimage``). Linear or cubic interpolation of the raw samples bends the mesh harmonics of a record
  whose speed varies (the error changes from one revolution to the next, so it is not synchronous and leaks
  into RES and DIFF).
* :class:`AngleMap` — the time at which the shaft reaches an angle, ``t = T(θ − E(θ))``: ``T`` a smooth
  interpolant of the references (a quintic spline of the pulse times against the pulse angles,
  :func:`pulse_map`, or a least-squares spline for tacho-less tracking), ``E`` the correction found from a mesh harmonic.
* :func:`refine` — the demodulation method of Bonnardot, Badaoui, Randall, Danière and Guillet (2005): the
  record resampled at the current angle, band-passed around a mesh harmonic ``Z1·h`` (half-width below
  ``Z1/2`` orders, so no other harmonic enters), the phase of its analytic signal divided by ``Z1·h`` is the
  angle. The part of that phase which repeats every revolution (integer shaft orders, the constant included) is
  the gear's own phase modulation — a pitted tooth's sidebands lie inside the band — and is *not* a tracking
  error: it is left in the signal, and only the non-synchronous part corrects the angle. Iterated
  :data:`REFINE_ITERATIONS` times.
* :func:`mesh_angle` — tacho-less: the phase of mesh harmonic 1 band-passed in time (Bonnardot et al. 2005;
  Combet & Gelman, MSSP 21 (2007) 2590–2606, use the same idea), its synchronous part projected out by a
  least-squares cubic spline of time against angle with a knot every revolution (a uniform cubic B-spline
  spanning whole revolutions is orthogonal to every integer shaft order), then :func:`refine`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline, make_interp_spline, make_lsq_spline
from scipy.ndimage import map_coordinates, spline_filter1d
from scipy.signal import firwin, resample_poly

__all__ = ["UPSAMPLE", "PASSBAND", "REFINE_ITERATIONS", "MIN_SNR_DB", "MIN_AMPLITUDE", "Upsampled", "AngleMap",
           "Refinement", "Assessment", "pulse_map", "assess", "refine", "desynchronise", "mesh_angle"]

#: Polyphase upsampling factor before the cubic interpolation.
UPSAMPLE: int = 4
#: Fraction of the Nyquist frequency passed (error ≤ 6e-5 up to 0.5, 6e-4 at 0.8); the FIR stops (< −80 dB) from 1.2×.
PASSBAND: float = 0.8
_FIR_HALF = 16            # FIR taps per side per phase
_KAISER_BETA = 8.0
#: Refinement passes (each resamples the record and corrects the angle).
REFINE_ITERATIONS: int = 2
#: The refinement is used only if the mesh harmonic's band holds this much more power than the record's noise
#: floor would put in it (then the phase noise is below ``sqrt(1/(2·SNR))`` = 0.07 rad)…
MIN_SNR_DB: float = 20.0
#: …and its analytic signal's amplitude never falls below this fraction of its median (no phase slip).
MIN_AMPLITUDE: float = 0.2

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


def pulse_map(times: NDArray[np.float64], pulses_per_rev: int, degree: int = 5) -> Callable[[NDArray], NDArray]:
    """Time against angle through the pulses, pulse ``k`` at ``2πk/N``: a quintic spline (``degree=5``; cubic
    below six pulses) or a cubic one (``degree=3``).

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
    step = -(-pulses_per_rev // KNOTS_PER_REV)
    k = degree if times.size > degree else 3
    if step == 1 or times.size < 3 * step + 12:
        return make_interp_spline(angle, times, k=k)
    inner = angle[step:-step:step]
    inner = inner[inner < angle[-1] - 0.5 * step * _TWO_PI / pulses_per_rev]
    knots = np.concatenate([np.full(k + 1, angle[0]), inner, np.full(k + 1, angle[-1])])
    return make_lsq_spline(angle, times, knots, k=k)


# --------------------------------------------------------------------------------------------------
# the phase of a mesh harmonic
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Refinement:
    """What the mesh-harmonic refinement did (or why it did not)."""

    used: bool
    harmonic: int            # the mesh harmonic h whose phase was used (0: none measurable)
    half_band: int           # band half-width [shaft orders]
    snr_db: float            # that band's power over the noise floor's share [dB]
    amplitude_min: float     # smallest analytic amplitude / median
    phase_rms: float         # rms non-synchronous phase of harmonic h at the final angle [rad]
    reason: str              # why it was not used ("" if used)
    noise_rms: float = math.nan  # the part of phase_rms the noise floor predicts [rad]


def _band_phase(spec: NDArray[np.complex128], m: int, n_rev: int, order: int, half: int
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Phase (unwrapped, relative to the line) and amplitude of the band ``order ± half`` orders, and the net
    phase slip over the record [rad] (0 when none), on a coarse grid of ``L`` points over the record."""
    c, w = n_rev * order, n_rev * half
    lng = scipy.fft.next_fast_len(max(4 * n_rev * (2 * half + 1), 64))
    base = np.zeros(lng, dtype=complex)
    base[: w + 1] = spec[c: c + w + 1]
    base[lng - w:] = spec[c - w: c]
    z = scipy.fft.ifft(base) * (2.0 * lng / m)
    amp = np.abs(z)
    ph = np.unwrap(np.angle(z))
    slip = ph[-1] - ph[0] + float(np.angle(z[0] / z[-1]))
    return ph, amp, slip


def _non_synchronous(psi: NDArray[np.float64], n_rev: int) -> NDArray[np.float64]:
    """``psi`` without its integer shaft orders (bins ``0, n_rev, 2·n_rev, …``: what repeats every revolution)."""
    p = scipy.fft.rfft(psi)
    p[::n_rev] = 0.0
    return scipy.fft.irfft(p, n=psi.size)


def _noise_floor(power: NDArray[np.float64], n_rev: int, z1: int, h: int) -> float:
    """Mean noise power per ``rfft`` bin around mesh harmonic ``h``: the median over the bins off the integer
    orders between orders ``Z1·(h ∓ ½)``, more than :data:`_SIDEBAND_CLEAR` orders from the harmonic, over ln 2
    (the mean of an exponential distribution is its median / ln 2). Local, so the sidebands a large tracking
    error spreads around the higher harmonics do not pass for noise. Zero when ``n_rev`` is 1 (every bin an
    integer order: no noise is told from the signal)."""
    lo = max(n_rev, int(math.ceil(n_rev * z1 * (h - 0.5))))
    top = min(power.size - 1, int(n_rev * z1 * (h + 0.5)))
    k = np.arange(lo, top + 1)
    off = (k % n_rev != 0) & (np.abs(k / n_rev - z1 * h) > _SIDEBAND_CLEAR)
    return float(np.median(power[k[off]]) / math.log(2.0)) if np.any(off) else 0.0


def _floor(power: NDArray[np.float64], n_rev: int, z1: int, harmonics: int) -> float:
    """The lowest of the local noise floors around mesh harmonics ``1 … harmonics`` (:func:`_noise_floor`):
    the noise is broadband, a tracking error's sidebands grow with the harmonic, so the least smeared
    neighbourhood (harmonic 1 when the angle is far off) measures the noise best."""
    hs = [h for h in range(1, harmonics + 1) if n_rev * z1 * (h - 0.5) < power.size - 1]
    return min((_noise_floor(power, n_rev, z1, h) for h in hs), default=0.0)


_SIDEBAND_CLEAR = 3.0   # orders around a mesh harmonic left out of the noise floor (a tracking error's sidebands)


@dataclass(frozen=True)
class _Band:
    """One mesh harmonic's band in an angle-domain spectrum."""

    harmonic: int
    psi: NDArray[np.float64]       # non-synchronous phase [rad] on the coarse grid
    amp_min: float                 # smallest analytic amplitude / median
    slip: float                    # net phase slip over the record [rad]
    snr: float                     # band power / the noise floor's share of it
    noise_var: float               # predicted variance of psi from the noise [rad²]

    @property
    def snr_db(self) -> float:
        return 10.0 * math.log10(self.snr) if self.snr > 0 else -math.inf


def _band(spec: NDArray[np.complex128], m: int, n_rev: int, z1: int, h: int, half: int, floor: float) -> _Band:
    c, w = n_rev * z1 * h, n_rev * half
    p_band = float(np.sum(np.abs(spec[c - w: c + w + 1]) ** 2))
    noise = floor * (2 * w + 1)
    snr = math.inf if noise <= 0 else p_band / noise
    ph, amp, slip = _band_phase(spec, m, n_rev, z1 * h, half)
    med = float(np.median(amp))
    # phase noise: the noise's quadrature part over the local amplitude, var = σn²·mean(1/A²), σn² = 2·noise/M²
    with np.errstate(divide="ignore"):
        noise_var = 2.0 * noise / m ** 2 * float(np.mean(1.0 / amp ** 2)) if med > 0 else math.inf
    return _Band(h, _non_synchronous(ph, n_rev), float(amp.min() / med) if med > 0 else 0.0, slip, snr, noise_var)


def _choose(spec: NDArray[np.complex128], m: int, n_rev: int, z1: int, harmonics: int
            ) -> tuple[_Band | None, int, str]:
    """The mesh harmonic whose phase promises the smallest angle noise (``noise_var/(Z1·h)²``; without noise the
    highest harmonic) among those that qualify (:data:`MIN_SNR_DB`, :data:`MIN_AMPLITUDE`, no phase slip);
    returns (its band or the last one measured, the band half-width, why none qualifies or "")."""
    half = (z1 - 1) // 2
    floor = _floor(np.abs(spec) ** 2, n_rev, z1, harmonics)
    best, last, reason = None, None, ""
    for h in range(1, harmonics + 1):
        if n_rev * (z1 * h + half) >= spec.size - 1:
            break
        b = _band(spec, m, n_rev, z1, h, half, floor)
        last = last or b
        if b.snr_db < MIN_SNR_DB:
            why = f"mesh harmonic {h}: {b.snr_db:.1f} dB over the noise (at least {MIN_SNR_DB:g} dB needed)"
        elif b.amp_min < MIN_AMPLITUDE:
            why = (f"mesh harmonic {h}: its amplitude falls to {b.amp_min:.2f} of its median (at least "
                   f"{MIN_AMPLITUDE:g}: the band is not dominated by the harmonic)")
        elif abs(b.slip) > math.pi:
            why = f"mesh harmonic {h}: its phase slips by {b.slip / _TWO_PI:.0f} cycles over the record"
        else:
            if best is None or b.noise_var / h ** 2 <= best.noise_var / best.harmonic ** 2:
                best = b
            continue
        reason = reason or why
    if best is None:
        return last, half, reason or "no mesh harmonic band below the Nyquist order"
    return best, half, ""


#: Over-subtraction of the phase noise: a bin of noise alone (exponentially distributed power) passes with
#: probability e^−4 ≈ 2 %.
_OVER_SUBTRACT = 4.0


def _wiener(psi: NDArray[np.float64], noise_var: float, n_rev: int, half: int) -> NDArray[np.float64]:
    """``psi`` with each frequency bin weighted by ``max(0, 1 − 4·noise/|bin|²)`` (spectral subtraction with
    over-subtraction, Boll 1979, a Wiener-like gain with the bin's own power as the estimate): the noise's
    phase spreads evenly over the band's ``n_rev·half`` bins, a tracking error's gathers in a few; without
    noise ``psi`` is returned whole."""
    if noise_var <= 0:
        return psi
    p = scipy.fft.rfft(psi)
    level = noise_var * psi.size ** 2 / (2.0 * n_rev * half)
    pw = np.abs(p) ** 2
    cut = _OVER_SUBTRACT * level
    gain = np.where(pw > cut, 1.0 - cut / np.maximum(pw, 1e-300), 0.0)
    return scipy.fft.irfft(p * gain, n=psi.size)


@dataclass(frozen=True)
class Assessment:
    """A map's record on the angle grid and the best mesh harmonic's band there (:func:`assess`)."""

    y_angle: NDArray[np.float64]
    band: _Band | None
    half: int
    reason: str               # why no harmonic qualifies for the refinement ("" if one does)

    @property
    def phase_rms(self) -> float:
        """R.m.s. non-synchronous phase of the band's harmonic [rad]; NaN when none is measurable."""
        b = self.band
        return math.nan if b is None or abs(b.slip) > math.pi else float(np.sqrt(np.mean(b.psi ** 2)))


def assess(sampler: Upsampled, amap: AngleMap, n_rev: int, points_per_rev: int, z1: int, harmonics: int
           ) -> Assessment:
    """The record read on the grid ``span·k/M`` (``M = n_rev·P``) through ``amap``, and its best mesh harmonic."""
    y_ang = sampler(amap.on_grid(n_rev * points_per_rev))
    b, half, reason = _choose(scipy.fft.rfft(y_ang), y_ang.size, n_rev, z1, harmonics)
    return Assessment(y_ang, b, half, reason)


def refine(sampler: Upsampled, amap: AngleMap, n_rev: int, points_per_rev: int, z1: int, harmonics: int,
           enabled: bool = True, first: Assessment | None = None,
           adjust: Callable[[AngleMap], AngleMap] | None = None) -> tuple[AngleMap, NDArray[np.float64], Refinement]:
    """Refine ``amap`` from the phase of a mesh harmonic (module docstring); return the map, the record on the
    grid ``2π·n_rev·k/M`` (``M = n_rev·P``) at the final angle, and what was done.

    Each pass takes the non-synchronous phase ``ψ`` of the chosen harmonic ``h`` (chosen again each pass: a
    higher one qualifies once the angle is closer), weights it against the phase noise the record's noise floor
    predicts (:func:`_wiener`), moves the angle by ``ψ/(Z1·h)`` and resamples the record. With
    ``enabled=False`` (or when no harmonic qualifies) the map is returned unchanged; the phase residual is still
    measured on the best harmonic when one is measurable, as the tracker's own error estimate. ``first``: the
    :func:`assess` of ``amap`` when already made; ``adjust``: applied to the map after the first correction
    (:func:`desynchronise`, which changes only what repeats every revolution and so commutes with the passes).
    """
    m = n_rev * points_per_rev
    a = first if first is not None else assess(sampler, amap, n_rev, points_per_rev, z1, harmonics)
    y_ang, b, half, reason = a.y_angle, a.band, a.half, a.reason
    if not enabled and not reason:
        reason = "not asked for"
    if b is None:
        return amap, y_ang, Refinement(False, 0, half, math.nan, math.nan, math.nan, reason)
    snr_db = b.snr_db
    if not reason:
        for it in range(REFINE_ITERATIONS):
            amap = amap.corrected(_wiener(b.psi, b.noise_var, n_rev, half) / (z1 * b.harmonic))
            if it == 0 and adjust is not None:
                amap = adjust(amap)
            y_ang = sampler(amap.on_grid(m))
            spec = scipy.fft.rfft(y_ang)
            nxt, _, why = _choose(spec, m, n_rev, z1, harmonics) if it + 1 < REFINE_ITERATIONS else (None, 0, "-")
            b = nxt if nxt is not None and not why else _band(spec, m, n_rev, z1, b.harmonic, half,
                                                              _floor(np.abs(spec) ** 2, n_rev, z1, harmonics))
            if abs(b.slip) > math.pi:
                reason = "the mesh phase slipped during the refinement"
                break
    rms = float(np.sqrt(np.mean(b.psi ** 2))) if abs(b.slip) <= math.pi else math.nan
    return amap, y_ang, Refinement(not reason, b.harmonic, half, snr_db, b.amp_min, rms, reason,
                                   math.sqrt(b.noise_var) if math.isfinite(b.noise_var) else math.nan)


def desynchronise(amap: AngleMap, n_rev: int, pulses_per_rev: int, degree: int = 5, per_rev: int = 16,
                  passes: int = 2) -> AngleMap:
    """Remove from a refined map the interpolation error of the pulses that repeats every revolution.

    After :func:`refine` the angle is exact but for what repeats every revolution — a mesh harmonic cannot tell
    it from the gear's own phase modulation — and between one-per-revolution pulses the spline's error has such
    a part (its average over the revolutions). That error is set by the smooth course of the speed, which the
    refined map holds: time against angle is fitted by the least-squares quintic with a knot every revolution
    (its uniform B-splines are orthogonal to every integer shaft order, so the fit is blind to what repeats),
    the pulses are placed on that smooth model and interpolated as :func:`pulse_map` does (``degree``), and the
    average over
    the revolutions of that interpolant's error — zero at the pulses — is taken out of the map.
    """
    lng = n_rev * per_rev
    th = amap.span * np.arange(lng + 1) / lng
    knots = np.concatenate([np.zeros(6), _TWO_PI * np.arange(1, n_rev), np.full(6, amap.span)])
    pulses = _TWO_PI * np.arange(n_rev * pulses_per_rev + 1) / pulses_per_rev
    out = amap
    for _ in range(passes):   # the smooth model is refitted on the corrected map; the correction applies to amap
        tt = out(th)
        smooth = make_lsq_spline(th, tt, knots, k=5)
        model = pulse_map(smooth(pulses), pulses_per_rev, degree)
        err = (model(th) - smooth(th))[:-1].reshape(n_rev, per_rev).mean(axis=0)
        out = amap.corrected(np.tile(err, n_rev) / np.gradient(tt, th)[:-1])
    return out


# --------------------------------------------------------------------------------------------------
# tacho-less: the angle from mesh harmonic 1
# --------------------------------------------------------------------------------------------------
#: Tacho-less search: the mesh frequency is looked for within this fraction of ``Z1 × the speed guess``.
MESH_SEARCH: float = 0.25


def mesh_angle(t0: float, fs: float, y: NDArray[np.float64], z1: int, shaft_hz_guess: float
               ) -> tuple[Callable[[NDArray], NDArray], float, float, float]:
    """Time against shaft angle from mesh harmonic 1 alone: ``(T, θ_end, t_first, t_last)``.

    The mesh frequency is the spectrum's peak within ±:data:`MESH_SEARCH` of ``Z1·shaft_hz_guess``; the record
    (extended by its mirror image, so the ends do not wrap) is band-passed to ±(Z1/2 − 1) shaft orders around
    it, its analytic phase / Z1 is the angle ``θ1(t)``, and ``T`` is the least-squares cubic spline of ``t``
    against ``θ1`` with a knot every revolution (synchronous phase modulation projected out). ``T`` covers the
    angles ``[0, θ_end]`` between the trusted times ``t_first … t_last`` (edge transients dropped).
    Raises ``ValueError`` with a reason when the record does not allow it.
    """
    n = y.size
    yy = y - y.mean()
    win = np.hanning(n)
    power = np.abs(scipy.fft.rfft(yy * win)) ** 2
    freqs = np.arange(power.size) * fs / n
    f_c = z1 * shaft_hz_guess
    sel = np.flatnonzero(np.abs(freqs - f_c) <= MESH_SEARCH * f_c)
    if sel.size < 3 or freqs[sel[-1]] >= 0.5 * fs * PASSBAND:
        raise ValueError(f"the mesh frequency {f_c:.5g} Hz (Z1 × the speed guess) is not below "
                         f"{PASSBAND:g} × the Nyquist frequency")
    f_m = float(freqs[sel[np.argmax(power[sel])]])
    half_hz = f_m / z1 * (z1 / 2.0 - 1.0)
    ext = np.concatenate([yy, yy[::-1]])
    spec = scipy.fft.fft(ext)
    f = scipy.fft.fftfreq(ext.size, 1.0 / fs)
    d = np.abs(f - f_m) / half_hz
    taper = np.where(d <= 0.75, 1.0, np.where(d < 1.0, 0.5 * (1 + np.cos(math.pi * (d - 0.75) / 0.25)), 0.0))
    z = scipy.fft.ifft(spec * taper * 2.0)[:n]
    margin = int(math.ceil(4.0 * fs / half_hz))
    if n <= 2 * margin + 16:
        raise ValueError("the record is too short for the mesh harmonic's band-pass")
    core = slice(margin, n - margin)
    amp = np.abs(z[core])
    if amp.min() < MIN_AMPLITUDE * float(np.median(amp)):
        raise ValueError(f"mesh harmonic 1 fades to {amp.min() / np.median(amp):.2f} of its median amplitude "
                         f"(at least {MIN_AMPLITUDE:g} needed to follow its phase)")
    phase = np.unwrap(np.angle(z))[core]
    tt = t0 + np.arange(n)[core] / fs
    step = max(1, int(fs / (f_m * 16)))                 # 16 points per mesh period
    th, ts = phase[::step] / z1, tt[::step]
    if not np.all(np.diff(th) > 0):
        raise ValueError("the mesh harmonic's phase does not increase: no steady rotation to follow")
    th = th - th[0]
    n_rev = int(math.floor(th[-1] / _TWO_PI))
    if n_rev < 2:
        raise ValueError(f"the band-passed record spans {th[-1] / _TWO_PI:.3g} revolutions")
    inner = _TWO_PI * np.arange(1, int(math.ceil(th[-1] / _TWO_PI)))
    inner = inner[inner < th[-1] - 0.5 * _TWO_PI]                # a knot every revolution
    spl = make_lsq_spline(th, ts, np.concatenate([np.zeros(4), inner, np.full(4, th[-1])]), k=3)
    return spl, float(th[-1]), float(ts[0]), float(ts[-1])
