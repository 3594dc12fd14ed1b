"""The phase of a mesh harmonic: the refinement of a shaft angle, and tacho-less tracking (docs/measured.md).

* :func:`refine` — the demodulation method of Bonnardot, El Badaoui, Randall, Danière and Guillet, MSSP 19
  (2005) 766–785: the record resampled at the current angle, band-passed around a mesh harmonic ``Z1·h``
  (half-width below ``Z1/2`` orders, so no other harmonic enters), the phase of its analytic signal divided by
  ``Z1·h`` is the angle. The part of that phase which repeats every revolution (integer shaft orders, the
  constant included) is the gear's own phase modulation — a pitted tooth's sidebands lie inside the band — and
  is *not* a tracking error: it is left in the signal, and only the non-synchronous part corrects the angle,
  weighted against the phase noise the record's noise floor predicts. :data:`REFINE_ITERATIONS` passes.
* :func:`mesh_angle` — tacho-less: the phase of mesh harmonic 1 band-passed in time (Bonnardot et al. 2005;
  Combet & Gelman, MSSP 21 (2007) 2590–2606, use the same idea), its synchronous part projected out by a
  least-squares cubic spline of time against angle with a knot every revolution (a uniform cubic B-spline
  spanning whole revolutions is orthogonal to every integer shaft order), then :func:`refine`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.typing import NDArray
from scipy.interpolate import make_lsq_spline

from .angle import PASSBAND, AngleMap, Upsampled

__all__ = ["REFINE_ITERATIONS", "MIN_SNR_DB", "MIN_AMPLITUDE", "MESH_SEARCH", "Refinement", "Assessment", "assess",
           "refine", "mesh_angle"]

#: Refinement passes (each resamples the record and corrects the angle).
REFINE_ITERATIONS: int = 2
#: The refinement is used only if the mesh harmonic's band holds this much more power than the record's noise
#: floor would put in it (then the phase noise is below ``sqrt(1/(2·SNR))`` = 0.07 rad)…
MIN_SNR_DB: float = 20.0
#: …and its analytic signal's amplitude never falls below this fraction of its median (no phase slip).
MIN_AMPLITUDE: float = 0.2

_TWO_PI = 2.0 * math.pi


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
    start = (amap, y_ang, b)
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
            if abs(b.slip) > math.pi:         # keep the angle as it came
                reason = "the mesh phase slipped during the refinement"
                amap, y_ang, b = start
                break
    rms = float(np.sqrt(np.mean(b.psi ** 2))) if abs(b.slip) <= math.pi else math.nan
    return amap, y_ang, Refinement(not reason, b.harmonic, half, snr_db, b.amp_min, rms, reason,
                                   math.sqrt(b.noise_var) if math.isfinite(b.noise_var) else math.nan)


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
