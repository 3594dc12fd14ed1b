"""Order-domain signals RAW, RES, DIFF and FSB and noise (docs/model.md §6, paper Section 4); spectra and envelope from
:mod:`gearviz.spectra`, re-exported here.

The chain applied to a simulated steady-state record ``(t, θ1(t), y1(t))`` is:

1. ``RAW(t) = y1 − mean(y1)``; white Gaussian noise of power ``var(RAW)/10^(SNR/10)`` is added here,
   before the decomposition (docs/model.md §6), seeded through :func:`numpy.random.default_rng`.
2. :func:`order_resample` puts the record on a uniform grid of ``M = n_rev · P`` pinion angles over
   exactly ``n_rev`` whole revolutions, so that shaft order ``q`` falls on FFT bin ``n_rev · q``.
3. :func:`decompose` splits the angle-domain record by zeroing FFT bins (``rfft``/``irfft``):

   ========  ==================================================================================
   signal    content
   ========  ==================================================================================
   RAW       the record minus its mean (DC bin zero)
   RES       RAW without the mesh harmonics, orders ``Z1·h``, ``h = 1 … n_harmonics``
   DIFF      RES without the sidebands ``Z1·h ± k``, ``k = 1 … sideband_orders``
   FSB       only those sidebands, ``FSB = RES − DIFF``
   ========  ==================================================================================

   Because every part is the inverse transform of a disjoint set of bins of one spectrum, the identities
   ``RAW = MESH + RES`` and ``RES = DIFF + FSB`` hold to round-off.

Choices recorded here (also in docs/model.md §6; the paper leaves them open):

* **Interpolation.** :func:`order_resample` uses a periodic cubic spline (``scipy.interpolate.CubicSpline``,
  ``bc_type="periodic"``) by default, or periodic linear interpolation (``numpy.interp`` with ``period``).
  The record is treated as one period of a periodic steady state: the sample at ``θ0 + 2π·n_rev`` is the
  sample at ``θ0``. The constant-speed model makes θ affine in t, but nothing here assumes it.
* **Default grid size.** ``P`` ≈ the number of time samples per revolution, so the resampled record has
  about as many points as the time record and no content is lost or invented; it is rounded up to make
  ``n_rev·P`` a 5-smooth (fast) FFT length, at most a few per cent more points.
* **Harmonics.** ``n_harmonics=None`` removes every mesh harmonic up to the Nyquist order; a sideband
  above the Nyquist order has no bin and is simply absent. An explicit ``n_harmonics`` must keep
  ``Z1·n_harmonics + sideband_orders`` below the Nyquist order.
* **Equivalent time axis.** For spectra in Hz, the angle grid is mapped to a uniform time axis with the
  mean shaft speed (least-squares slope of θ against t): ``fs_eq = P · f_shaft``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, check_int, check_range
from .order_domain import Decomposition, _as_signal, _readonly, decompose, order_resample
from .params import COMMON, Integer, Number, Schema, check_param
from .spectra import amplitude_spectrum, envelope, envelope_from_rfft, one_sided_scale, order_spectrum

__all__ = [
    "check_seed",
    "check_signal_options",
    "check_snr",
    "Decomposition",
    "SignalSet",
    "SIGNAL_KEYS",
    "SIGNAL_LABELS",
    "SNR_RANGE_DB",
    "SignalOptions",
    "order_resample",
    "decompose",
    "amplitude_spectrum",
    "order_spectrum",
    "envelope",
    "envelope_from_rfft",
    "one_sided_scale",
    "add_noise",
    "noise_reference_var",
    "UnitNoise",
    "unit_noise",
    "with_noise",
    "make_signals",
]

#: Keys of the four analysed signals, in the order of the feature list of docs/model.md §7.
SIGNAL_KEYS: tuple[str, ...] = ("raw", "res", "diff", "fsb")
#: Their labels, as in the feature names (``RAW-F1`` …) and on screen.
SIGNAL_LABELS: dict[str, str] = {k: k.upper() for k in SIGNAL_KEYS}

_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------------------------------
# noise
# --------------------------------------------------------------------------------------------------
#: Allowed SNR range [dB].
SNR_RANGE_DB: tuple[float, float] = (-60.0, 200.0)
#: Largest mesh-harmonic count and sideband order a request may name (the record's Nyquist order bounds them
#: further, :func:`decompose`).
MAX_HARMONICS: int = 1000
MAX_SIDEBAND_ORDERS: int = 100


class SignalOptions(Schema):
    """The noise and decomposition settings of an analysis (docs/model.md §6): one description of each."""

    snr_db = Number(None, allow_None=True, bounds=SNR_RANGE_DB, unit="dB", label="SNR [dB]", precedence=COMMON,
                    doc="Signal-to-noise ratio of the added white noise [dB]; empty: no noise")
    seed = Integer(0, bounds=(0, 2**32 - 1), label="first seed",
                   doc="Seed of the first noise realisation (seeds seed … seed + seeds − 1)")
    n_harmonics = Integer(None, allow_None=True, bounds=(1, MAX_HARMONICS), label="mesh harmonics removed",
                          doc="Mesh harmonics removed from RAW for RES and DIFF; empty: every one below Nyquist")
    sideband_orders = Integer(1, bounds=(1, MAX_SIDEBAND_ORDERS), label="sideband orders",
                              doc="Shaft-order sidebands on each side of a mesh harmonic removed for DIFF and kept "
                                  "for FSB")


def check_snr(snr_db: object) -> float | None:
    """``snr_db`` in its range (``None``: no noise), else :class:`InputError` naming the field."""
    return check_param(SignalOptions, "snr_db", snr_db)


def check_seed(seed: object) -> int:
    """``seed`` as a whole number in its range, else :class:`InputError` naming the field."""
    return check_param(SignalOptions, "seed", seed)


def check_signal_options(n_harmonics: object, sideband_orders: object) -> tuple[int | None, int]:
    """``n_harmonics`` (``None``: all below Nyquist) and ``sideband_orders`` as whole numbers in their ranges, else
    :class:`InputError` naming the field; where a request enters (API, scenario), before any cache key is built."""
    return (check_param(SignalOptions, "n_harmonics", n_harmonics),
            check_param(SignalOptions, "sideband_orders", sideband_orders))


def add_noise(y: ArrayLike, snr_db: float | None, seed: int = 0, reference_var: float | None = None) -> NDArray[np.float64]:
    """Add seeded white Gaussian noise at a given SNR (docs/model.md §6).

    Parameters
    ----------
    y
        Signal (1-D, finite).
    snr_db
        Signal-to-noise ratio [dB] in ``[-60, 200]``; the noise power is ``var(y)/10^(snr_db/10)``
        (or ``reference_var/10^(snr_db/10)``). ``None`` means no noise (a copy of ``y`` is returned).
    seed
        Integer ≥ 0 for :func:`numpy.random.default_rng`: the same seed gives the identical output.
    reference_var
        The variance the SNR refers to [unit of ``y`` squared], finite and ≥ 0; ``None`` (the paper's reading):
        ``var(y)``, the signal's own. A given value (e.g. the healthy record's variance) puts the same absolute
        noise on every signal (docs/model.md §6, noise reference).

    Returns
    -------
    ndarray
        ``y + n`` with ``n ~ N(0, var(y)/10^(snr_db/10))`` i.i.d.
    """
    snr = check_snr(snr_db)
    seed = check_seed(seed)
    a = _as_signal("y", y, min_len=1)
    if reference_var is not None:
        reference_var = check_range("reference_var", reference_var, 0.0, None)
    if snr is None:
        return a.copy()
    power = float(np.var(a)) if reference_var is None else reference_var
    return a + _noise_sigma(power, snr) * _unit_normal(seed, a.size)


def _noise_sigma(power: float, snr: float) -> float:
    """Noise amplitude for an SNR [dB] over a signal power [unit²]: ``sqrt(power / 10^(SNR/10))``."""
    return math.sqrt(power / 10.0 ** (snr / 10.0))


def _unit_normal(seed: int, n: int) -> NDArray[np.float64]:
    """``n`` samples of the seed's white Gaussian noise of unit variance (:func:`numpy.random.default_rng`)."""
    return np.random.default_rng(seed).standard_normal(n)


def noise_reference_var(y1: ArrayLike) -> float:
    """The variance a record's RAW has, ``var(y1 − mean y1)`` [m²]: the noise reference of the healthy record.

    Computed exactly as :func:`make_signals` computes the power of its own RAW, so the healthy condition's
    noise is the same whether the noise refers to each condition or to the healthy one.
    """
    yy = _as_signal("y1", y1, min_len=1)
    return float(np.var(yy - float(np.mean(yy))))


# --------------------------------------------------------------------------------------------------
# the convenience chain
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SignalSet(Mapping):
    """The four analysed signals of one record and their axes (docs/model.md §6).

    It is a read-only mapping ``{"raw", "res", "diff", "fsb"} → array`` so it can be handed directly to
    :func:`gearviz.features.feature_matrix`; equality is identity (it holds arrays).

    Attributes
    ----------
    angle
        Uniform pinion-angle grid [rad] over ``n_rev`` revolutions (``M`` points, end excluded).
    time, fs
        Equivalent uniform time axis [s] and sampling rate [Hz] of the angle grid at the mean shaft speed,
        for spectra in Hz (``fs = points_per_rev · shaft_freq``).
    decomposition
        The :class:`Decomposition` (``raw``, ``res``, ``diff``, ``fsb``, ``mesh``, masks and orders).
    y_time, t
        The mean-removed (and noisy, if asked) time record that was resampled, and its sample times.
    offset
        ``mean(y1)`` [m]: the static deflection removed from RAW.
    shaft_freq, mesh_freq
        Mean pinion shaft frequency [Hz] and the mesh frequency ``Z1 · shaft_freq``.
    n_rev, Z1, snr_db, seed
        Settings used.
    """

    angle: NDArray[np.float64]
    time: NDArray[np.float64]
    fs: float
    decomposition: Decomposition
    y_time: NDArray[np.float64]
    t: NDArray[np.float64]
    offset: float
    shaft_freq: float
    mesh_freq: float
    n_rev: int
    Z1: int
    snr_db: float | None
    seed: int

    __eq__ = object.__eq__
    __hash__ = object.__hash__

    raw = property(lambda self: self.decomposition.raw, doc="RAW on the angle grid.")
    res = property(lambda self: self.decomposition.res, doc="RES on the angle grid.")
    diff = property(lambda self: self.decomposition.diff, doc="DIFF on the angle grid.")
    fsb = property(lambda self: self.decomposition.fsb, doc="FSB on the angle grid.")

    @property
    def points_per_rev(self) -> int:
        """Grid points per revolution."""
        return self.angle.size // self.n_rev

    def __getitem__(self, key: str) -> NDArray[np.float64]:
        if key not in SIGNAL_KEYS:
            raise KeyError(key)
        return getattr(self.decomposition, key)

    def __iter__(self) -> Iterator[str]:
        return iter(SIGNAL_KEYS)

    def __len__(self) -> int:
        return len(SIGNAL_KEYS)


@dataclass(frozen=True, eq=False)
class UnitNoise:
    """One seed's white noise of unit variance on a record's time samples (``y_time``) and resampled and
    decomposed like the record (``decomposition``). Every step after the noise is added is linear (resampling,
    FFT bin masks), so a noisy :class:`SignalSet` is the clean one plus σ times this (:func:`with_noise`)."""

    seed: int
    y_time: NDArray[np.float64]
    decomposition: Decomposition


def unit_noise(theta: ArrayLike, n_rev: int, Z1: int, seed: int, n_harmonics: int | None = None,
               sideband_orders: int = 1, *, points_per_rev: int | None = None, method: str = "cubic") -> UnitNoise:
    """The :class:`UnitNoise` of ``seed`` on the record with pinion angles ``theta`` (options as :func:`make_signals`)."""
    th = _as_signal("theta", theta, min_len=4)
    seed = check_seed(seed)
    n = _unit_normal(seed, th.size)
    _, y_ang = order_resample(th, n, n_rev, points_per_rev, method=method)
    return UnitNoise(seed=seed, y_time=_readonly(n), decomposition=decompose(y_ang, n_rev, Z1, n_harmonics,
                                                                               sideband_orders))


def with_noise(clean: SignalSet, noise: UnitNoise, snr_db: float, reference_var: float | None = None) -> SignalSet:
    """``clean`` (made without noise) with the noise of ``noise`` at ``snr_db`` [dB] (docs/model.md §6).

    The noise power is ``var(RAW)/10^(SNR/10)`` with RAW the clean mean-removed time record (or
    ``reference_var/10^(SNR/10)``), as :func:`add_noise`; every signal is ``clean + σ·noise`` (to round-off what
    resampling and decomposing the noisy record gives).
    """
    snr = check_snr(snr_db)
    if snr is None:
        raise InputError("snr_db", "must be a number of dB (use the clean SignalSet for no noise)")
    if clean.snr_db is not None:
        raise InputError("clean", "must be a SignalSet made without noise")
    c, u = clean.decomposition, noise.decomposition
    if (noise.y_time.size != clean.y_time.size or u.raw.size != c.raw.size or u.n_rev != c.n_rev or u.Z1 != c.Z1
            or u.n_harmonics != c.n_harmonics or u.n_sidebands != c.n_sidebands):
        raise InputError("noise", "was made for another record or other decomposition options")
    if reference_var is not None:
        reference_var = check_range("reference_var", reference_var, 0.0, None)
    sigma = _noise_sigma(float(np.var(clean.y_time)) if reference_var is None else reference_var, snr)
    parts = {k: _readonly(getattr(c, k) + sigma * getattr(u, k)) for k in ("raw", "mesh", "res", "diff", "fsb")}
    return replace(clean, decomposition=replace(c, **parts), y_time=_readonly(clean.y_time + sigma * noise.y_time),
                   snr_db=snr, seed=noise.seed)


def make_signals(t: ArrayLike, theta: ArrayLike, y1: ArrayLike, n_rev: int = 4, Z1: int = 19,
                 snr_db: float | None = None, seed: int = 0, n_harmonics: int | None = None,
                 sideband_orders: int = 1, *, points_per_rev: int | None = None,
                 method: str = "cubic", noise_ref_var: float | None = None) -> SignalSet:
    """RAW, RES, DIFF and FSB of a simulated steady-state record (docs/model.md §6).

    Steps: remove the mean of ``y1``; add noise (:func:`add_noise`, power ``var(RAW)/10^(SNR/10)``);
    resample to the angle grid (:func:`order_resample`); decompose (:func:`decompose`). Both last steps are
    linear, so the noise is resampled and decomposed on its own and added (:func:`unit_noise`,
    :func:`with_noise`): a cache of the clean set and of each seed's unit noise makes a new SNR cost a sum.

    Parameters
    ----------
    t
        Sample times [s], uniform, strictly increasing.
    theta
        Pinion angle [rad] at each sample, strictly increasing, covering exactly ``n_rev`` revolutions.
    y1
        Pinion displacement [m] at each sample.
    n_rev
        Whole revolutions in the record (integer ≥ 1; default 4).
    Z1
        Pinion teeth (mesh order).
    snr_db, seed
        Noise level [dB] (``None``: no noise) and RNG seed, see :func:`add_noise`.
    n_harmonics, sideband_orders
        Decomposition options, see :func:`decompose`.
    points_per_rev, method
        Resampling options, see :func:`order_resample`.
    noise_ref_var
        Variance the SNR refers to [m²] (:func:`add_noise`'s ``reference_var``); ``None``: this record's RAW.

    Returns
    -------
    SignalSet
    """
    tt = _as_signal("t", t, min_len=4)
    th = _as_signal("theta", theta, min_len=4)
    yy = _as_signal("y1", y1, min_len=4)
    if th.size != tt.size:
        raise InputError("theta", f"length {th.size} does not match t's length {tt.size}")
    if yy.size != tt.size:
        raise InputError("y1", f"length {yy.size} does not match t's length {tt.size}")
    dt = np.diff(tt)
    if not np.all(dt > 0):
        raise InputError("t", "must be strictly increasing")
    dt_mean = (tt[-1] - tt[0]) / (tt.size - 1)
    if np.max(np.abs(dt - dt_mean)) > 1e-6 * dt_mean:
        raise InputError("t", "must be uniformly sampled (steps equal within 1e-6 relative)")
    n_rev = check_int("n_rev", n_rev, 1)
    snr = check_snr(snr_db)
    seed = check_seed(seed)

    offset = float(np.mean(yy))
    y_time = yy - offset
    angle, y_ang = order_resample(th, y_time, n_rev, points_per_rev, method=method)
    dec = decompose(y_ang, n_rev, Z1, n_harmonics, sideband_orders)

    tc = tt - tt.mean()
    omega = float(np.dot(tc, th - th.mean()) / np.dot(tc, tc))  # mean shaft speed [rad/s]
    shaft_freq = omega / _TWO_PI
    ppr = angle.size // n_rev
    fs_eq = ppr * shaft_freq
    time = tt[0] + np.arange(angle.size, dtype=float) / fs_eq
    clean = SignalSet(
        angle=_readonly(angle), time=_readonly(time), fs=fs_eq, decomposition=dec, y_time=_readonly(y_time),
        t=_readonly(tt.copy()), offset=offset, shaft_freq=shaft_freq, mesh_freq=dec.Z1 * shaft_freq,
        n_rev=n_rev, Z1=dec.Z1, snr_db=None, seed=seed,
    )
    if snr is None:
        return clean
    noise = unit_noise(th, n_rev, dec.Z1, seed, n_harmonics, sideband_orders, points_per_rev=points_per_rev,
                       method=method)
    return with_noise(clean, noise, snr, noise_ref_var)
