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
from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from .errors import InputError, check_int, check_range
from .spectra import amplitude_spectrum, envelope, envelope_from_rfft, one_sided_scale, order_spectrum

__all__ = [
    "Decomposition",
    "SignalSet",
    "SIGNAL_KEYS",
    "SIGNAL_LABELS",
    "SNR_RANGE_DB",
    "order_resample",
    "decompose",
    "amplitude_spectrum",
    "order_spectrum",
    "envelope",
    "envelope_from_rfft",
    "one_sided_scale",
    "add_noise",
    "noise_reference_var",
    "make_signals",
]

#: Keys of the four analysed signals, in the order of the feature list of docs/model.md §7.
SIGNAL_KEYS: tuple[str, ...] = ("raw", "res", "diff", "fsb")
#: Their labels, as in the feature names (``RAW-F1`` …) and on screen.
SIGNAL_LABELS: dict[str, str] = {k: k.upper() for k in SIGNAL_KEYS}

_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------------
def _as_signal(field: str, x: ArrayLike, min_len: int = 2) -> NDArray[np.float64]:
    """A finite 1-D float array of at least ``min_len`` samples, or :class:`InputError`."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, "must be a 1-D array of numbers") from None
    if a.ndim != 1:
        raise InputError(field, f"must be 1-D, got shape {a.shape}")
    if a.size < min_len:
        raise InputError(field, f"needs at least {min_len} samples, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise InputError(field, "must contain finite numbers only (no NaN or inf)")
    return a


def _readonly(a: NDArray) -> NDArray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------------------------------
# order resampling
# --------------------------------------------------------------------------------------------------
def _fast_points_per_rev(n_samples: int, n_rev: int) -> int:
    """Smallest 5-smooth ``P ≥ round(n_samples/n_rev)`` (and ≥ 4): a fast FFT length per revolution.

    When ``n_rev`` is 5-smooth (1, 2, 3, 4, 5, 6, 8, …) the whole record ``n_rev·P`` is a fast length too; for
    other ``n_rev`` (7, 11, …) no ``P`` can make it one, and a 5-smooth ``P`` is the best there is.
    """
    return int(scipy.fft.next_fast_len(max(4, int(round(n_samples / n_rev))), real=True))


def order_resample(theta: ArrayLike, y: ArrayLike, n_rev: int, points_per_rev: int | None = None,
                   *, method: str = "cubic") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Resample a record to a uniform grid over exactly ``n_rev`` shaft revolutions (docs/model.md §6).

    Parameters
    ----------
    theta
        Shaft (pinion) angle of each sample [rad], strictly increasing. It must cover ``n_rev`` whole
        revolutions starting at ``theta[0]``: either periodically (the last sample less than two sample
        steps before ``theta[0] + 2π·n_rev``) or including the end point (samples up to at most a sample
        step past it are dropped, the record being one period of a steady state).
    y
        Signal value at each sample (same length as ``theta``).
    n_rev
        Number of whole revolutions covered, integer ≥ 1.
    points_per_rev
        Grid points per revolution ``P`` (≥ 4). Default: the number of samples per revolution, rounded,
        then raised to the nearest value that makes ``M = n_rev·P`` a 5-smooth FFT length (for 4 revolutions
        at 100 kHz, 3331 → 3375 points, +1.3 %): a prime factor such as 3331 makes every FFT of the record
        (decomposition, spectra, Hilbert envelope) several times slower.
    method
        ``"cubic"`` (default): periodic cubic spline through the samples; ``"linear"``: periodic
        linear interpolation. Both wrap: the value at ``theta[0] + 2π·n_rev`` is ``y[0]``.

    Returns
    -------
    angle_grid, y_angle
        ``angle_grid[k] = theta[0] + 2π·n_rev·k/M`` for ``k = 0 … M−1`` with ``M = n_rev·P`` (the end
        point excluded: the grid is periodic), and the interpolated signal. Shaft order ``q`` falls on
        bin ``n_rev·q`` of ``numpy.fft.rfft(y_angle)``.
    """
    n_rev = check_int("n_rev", n_rev, 1)
    th = _as_signal("theta", theta, min_len=4)
    yy = _as_signal("y", y, min_len=4)
    if th.size != yy.size:
        raise InputError("y", f"length {yy.size} does not match theta's length {th.size}")
    steps = np.diff(th)
    if not np.all(steps > 0):
        raise InputError("theta", "must be strictly increasing")
    if method not in ("cubic", "linear"):
        raise InputError("method", f"must be 'cubic' or 'linear', got {method!r}")
    full = _TWO_PI * n_rev
    end = th[0] + full
    max_step = float(steps.max())
    tol = 1e-9 * full
    if th[-1] > end + max_step + tol:
        raise InputError("theta", f"covers {(th[-1] - th[0]) / _TWO_PI:.4g} revolutions; expected exactly "
                                  f"n_rev = {n_rev} (at most one sample step more)")
    keep = th < end - tol
    th_k, y_k = th[keep], yy[keep]
    if end - th_k[-1] > 2.0 * max_step + tol:
        raise InputError("theta", f"covers {(th[-1] - th[0]) / _TWO_PI:.4g} revolutions; expected exactly "
                                  f"n_rev = {n_rev} (at most two sample steps less)")
    if points_per_rev is None:
        points_per_rev = _fast_points_per_rev(th_k.size, n_rev)
    ppr = check_int("points_per_rev", points_per_rev, 4)
    m = n_rev * ppr
    grid = th[0] + full * (np.arange(m, dtype=float) / m)
    if method == "linear":
        y_ang = np.interp(grid, th_k, y_k, period=full)
    else:
        spline = CubicSpline(np.append(th_k, end), np.append(y_k, y_k[0]), bc_type="periodic")
        y_ang = spline(grid)
    return grid, np.asarray(y_ang, dtype=float)


# --------------------------------------------------------------------------------------------------
# decomposition
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Decomposition:
    """RAW/RES/DIFF/FSB of one angle-domain record (docs/model.md §6); arrays are read-only.

    Attributes
    ----------
    raw, mesh, res, diff, fsb
        Signals on the angle grid: ``raw = mesh + res`` and ``res = diff + fsb`` to round-off.
    mesh_mask, sideband_mask
        Boolean masks over the ``rfft`` bins ``0 … M//2`` that were assigned to the mesh harmonics and to
        their sidebands.
    mesh_orders, sideband_orders
        The shaft orders removed: ``Z1·h`` and ``Z1·h ± k`` (those below or at the Nyquist order).
    n_rev, Z1, n_harmonics, n_sidebands
        Settings used (``n_harmonics`` resolved to a number when ``None`` was asked).
    """

    raw: NDArray[np.float64]
    mesh: NDArray[np.float64]
    res: NDArray[np.float64]
    diff: NDArray[np.float64]
    fsb: NDArray[np.float64]
    mesh_mask: NDArray[np.bool_]
    sideband_mask: NDArray[np.bool_]
    mesh_orders: NDArray[np.int64]
    sideband_orders: NDArray[np.int64]
    n_rev: int
    Z1: int
    n_harmonics: int
    n_sidebands: int

    @property
    def nyquist_order(self) -> float:
        """Highest shaft order on the grid, ``(M//2)/n_rev``."""
        return (self.raw.size // 2) / self.n_rev


def _resolve_orders(m: int, n_rev: int, Z1: int, n_harmonics: int | None, sideband_orders: int
                    ) -> tuple[int, int, int]:
    """Validate the decomposition options against a grid of ``m`` points; return (Z1, n_h, n_sb)."""
    Z1 = check_int("Z1", Z1, 3)
    k_max = (Z1 - 1) // 2  # largest integer strictly below Z1/2
    sideband_orders = check_int("sideband_orders", sideband_orders, 1, k_max)
    nyq = (m // 2) / n_rev
    if Z1 + sideband_orders >= nyq:
        raise InputError("points_per_rev", f"the grid's Nyquist order {nyq:g} must exceed Z1 + sideband_orders "
                                           f"= {Z1 + sideband_orders}: use more points per revolution")
    h_max_explicit = int(math.floor((nyq - sideband_orders) / Z1))
    if Z1 * h_max_explicit + sideband_orders >= nyq:  # strictly below the Nyquist order
        h_max_explicit -= 1
    if n_harmonics is None:
        n_h = int(math.floor(nyq / Z1))  # every mesh harmonic up to the Nyquist order
    else:
        n_h = check_int("n_harmonics", n_harmonics, 1, h_max_explicit)
    return Z1, n_h, sideband_orders


def decompose(y_angle: ArrayLike, n_rev: int, Z1: int = 19, n_harmonics: int | None = None,
              sideband_orders: int = 1) -> Decomposition:
    """Split an angle-domain record into RAW, RES, DIFF and FSB by zeroing FFT bins (docs/model.md §6).

    Parameters
    ----------
    y_angle
        Record on a uniform angle grid over exactly ``n_rev`` revolutions (see :func:`order_resample`);
        shaft order ``q`` is bin ``n_rev·q``.
    n_rev
        Number of revolutions on the grid, integer ≥ 1.
    Z1
        Pinion teeth: the mesh order (integer ≥ 3).
    n_harmonics
        Number of mesh harmonics ``h = 1 … n_harmonics`` removed from RAW to form RES; ``None`` (default)
        removes all up to the Nyquist order. Explicit values must satisfy
        ``Z1·n_harmonics + sideband_orders < Nyquist order``.
    sideband_orders
        Sidebands ``Z1·h ± k`` for ``k = 1 … sideband_orders`` go to FSB (default 1: the first-order
        sidebands of docs/model.md §6); integer in ``[1, Z1/2)``.

    Returns
    -------
    Decomposition
        With ``raw = y − mean(y)`` (bin 0 zeroed), ``res = raw − mesh``, ``diff = res − fsb``, all computed
        as ``irfft`` of disjoint bin sets so the identities hold to round-off.
    """
    n_rev = check_int("n_rev", n_rev, 1)
    y = _as_signal("y_angle", y_angle, min_len=8)
    m = y.size
    Z1, n_h, n_sb = _resolve_orders(m, n_rev, Z1, n_harmonics, sideband_orders)
    n_bins = m // 2 + 1
    mesh_orders = Z1 * np.arange(1, n_h + 1, dtype=np.int64)
    ks = np.arange(1, n_sb + 1, dtype=np.int64)
    sb = np.concatenate([mesh_orders[:, None] - ks[None, ::-1], mesh_orders[:, None] + ks[None, :]], axis=1)
    sb_orders = np.sort(sb.ravel())
    sb_orders = sb_orders[n_rev * sb_orders < n_bins]
    mesh_mask = np.zeros(n_bins, dtype=bool)
    mesh_mask[n_rev * mesh_orders[n_rev * mesh_orders < n_bins]] = True
    sb_mask = np.zeros(n_bins, dtype=bool)
    sb_mask[n_rev * sb_orders] = True

    spec = scipy.fft.rfft(y)
    spec[0] = 0.0  # RAW: mean removed
    raw = scipy.fft.irfft(spec, n=m)
    mesh = scipy.fft.irfft(np.where(mesh_mask, spec, 0.0), n=m)
    res_spec = np.where(mesh_mask, 0.0, spec)
    res = scipy.fft.irfft(res_spec, n=m)
    fsb = scipy.fft.irfft(np.where(sb_mask, res_spec, 0.0), n=m)
    diff = scipy.fft.irfft(np.where(sb_mask, 0.0, res_spec), n=m)
    return Decomposition(
        raw=_readonly(raw), mesh=_readonly(mesh), res=_readonly(res), diff=_readonly(diff), fsb=_readonly(fsb),
        mesh_mask=_readonly(mesh_mask), sideband_mask=_readonly(sb_mask),
        mesh_orders=_readonly(mesh_orders[n_rev * mesh_orders < n_bins]), sideband_orders=_readonly(sb_orders),
        n_rev=n_rev, Z1=Z1, n_harmonics=n_h, n_sidebands=n_sb,
    )


# --------------------------------------------------------------------------------------------------
# noise
# --------------------------------------------------------------------------------------------------
#: Allowed SNR range [dB].
SNR_RANGE_DB: tuple[float, float] = (-60.0, 200.0)


def _check_snr(snr_db: object) -> float | None:
    return None if snr_db is None else check_range("snr_db", snr_db, *SNR_RANGE_DB, unit=" dB")


def _check_seed(seed: object) -> int:
    return check_int("seed", seed, 0, 2**32 - 1)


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
    snr = _check_snr(snr_db)
    seed = _check_seed(seed)
    a = _as_signal("y", y, min_len=1)
    if reference_var is not None:
        reference_var = check_range("reference_var", reference_var, 0.0, None)
    if snr is None:
        return a.copy()
    power = float(np.var(a)) if reference_var is None else reference_var
    sigma = math.sqrt(power / 10.0 ** (snr / 10.0))
    rng = np.random.default_rng(seed)
    return a + sigma * rng.standard_normal(a.size)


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


def make_signals(t: ArrayLike, theta: ArrayLike, y1: ArrayLike, n_rev: int = 4, Z1: int = 19,
                 snr_db: float | None = None, seed: int = 0, n_harmonics: int | None = None,
                 sideband_orders: int = 1, *, points_per_rev: int | None = None,
                 method: str = "cubic", noise_ref_var: float | None = None) -> SignalSet:
    """RAW, RES, DIFF and FSB of a simulated steady-state record (docs/model.md §6).

    Steps: remove the mean of ``y1``; add noise (:func:`add_noise`, power ``var(RAW)/10^(SNR/10)``);
    resample to the angle grid (:func:`order_resample`); decompose (:func:`decompose`).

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
    snr = _check_snr(snr_db)
    seed = _check_seed(seed)

    offset = float(np.mean(yy))
    y_time = add_noise(yy - offset, snr, seed, reference_var=noise_ref_var)
    angle, y_ang = order_resample(th, y_time, n_rev, points_per_rev, method=method)
    dec = decompose(y_ang, n_rev, Z1, n_harmonics, sideband_orders)

    tc = tt - tt.mean()
    omega = float(np.dot(tc, th - th.mean()) / np.dot(tc, tc))  # mean shaft speed [rad/s]
    shaft_freq = omega / _TWO_PI
    ppr = angle.size // n_rev
    fs_eq = ppr * shaft_freq
    time = tt[0] + np.arange(angle.size, dtype=float) / fs_eq
    return SignalSet(
        angle=_readonly(angle), time=_readonly(time), fs=fs_eq, decomposition=dec, y_time=_readonly(y_time),
        t=_readonly(tt.copy()), offset=offset, shaft_freq=shaft_freq, mesh_freq=dec.Z1 * shaft_freq,
        n_rev=n_rev, Z1=dec.Z1, snr_db=snr, seed=seed,
    )
