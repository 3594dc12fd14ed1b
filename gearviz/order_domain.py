"""The angle domain of docs/model.md §6: order resampling of a record onto whole revolutions
(:func:`order_resample`) and its split into RAW, MESH, RES, DIFF and FSB by FFT bins (:func:`decompose`).

Both are linear in the record (what lets :mod:`gearviz.signals` resample and decompose a seed's noise once and
add it at any SNR). The choices (periodic cubic spline, the grid size, the harmonics removed) are recorded in
:mod:`gearviz.signals` and docs/model.md §6. Re-exported by :mod:`gearviz.signals`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from .errors import InputError, check_int

__all__ = ["Decomposition", "order_resample", "decompose"]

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
