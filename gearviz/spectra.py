"""Spectra and the envelope of order-domain records (docs/model.md §6–§7): the one-sided amplitude convention, spectra
against frequency or shaft order, and the Hilbert envelope; one implementation each, shared by
:mod:`gearviz.signals`, :mod:`gearviz.features` and the views.
"""

from __future__ import annotations

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, check_int, check_range

__all__ = ["one_sided_scale", "amplitude_spectrum", "order_spectrum", "envelope_from_rfft", "envelope"]


def one_sided_scale(z: NDArray[np.complex128], n: int, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """One-sided amplitudes from the ``rfft`` ``z`` of records of ``n`` samples (last axis; docs/model.md §7).

    ``|z|·2/n`` between DC and Nyquist, ``|z|/n`` at DC and (even ``n``) Nyquist: a sine of amplitude ``A``
    on a bin reads ``A``. ``out`` (same shape as ``z``) receives the result when given.
    """
    amp = np.abs(z, out=out)
    amp *= 2.0 / n
    amp[..., 0] *= 0.5
    if n % 2 == 0:
        amp[..., -1] *= 0.5
    return amp


def amplitude_spectrum(x: ArrayLike, fs: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One-sided amplitude spectrum in Hz (docs/model.md §7 convention).

    Parameters
    ----------
    x
        Signal, sampled uniformly; arrays of several signals are transformed along the last axis.
    fs
        Sampling rate [Hz], > 0.

    Returns
    -------
    freq, amp
        ``freq[k] = k·fs/N`` for the lines ``k = 0 … ⌊N/2⌋``; ``amp[0] = |FFT₀|/N``,
        ``amp[k] = 2|FFT_k|/N`` between DC and Nyquist, ``|FFT_{N/2}|/N`` at Nyquist for even ``N``:
        a sine of amplitude ``A`` on a bin reads ``A``.
    """
    fs = check_range("fs", fs, 0.0, lo_open=True, unit=" Hz")
    a = np.asarray(x, dtype=float)
    if a.ndim < 1 or a.shape[-1] < 2:
        raise InputError("x", "needs at least 2 samples along its last axis")
    n = a.shape[-1]
    freq = np.arange(n // 2 + 1, dtype=float) * (fs / n)
    return freq, one_sided_scale(scipy.fft.rfft(a, axis=-1), n)


def order_spectrum(x: ArrayLike, n_rev: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One-sided amplitude spectrum against shaft order for an angle-domain record (docs/model.md §6–§7).

    Parameters
    ----------
    x
        Record on a uniform angle grid over exactly ``n_rev`` revolutions (last axis).
    n_rev
        Number of revolutions, integer ≥ 1.

    Returns
    -------
    orders, amp
        ``orders[k] = k/n_rev`` (so order ``q`` is line ``n_rev·q``) and the amplitudes with the same
        convention as :func:`amplitude_spectrum`.
    """
    n_rev = check_int("n_rev", n_rev, 1)
    a = np.asarray(x, dtype=float)
    if a.ndim < 1 or a.shape[-1] < 2:
        raise InputError("x", "needs at least 2 samples along its last axis")
    n = a.shape[-1]
    return np.arange(n // 2 + 1, dtype=float) / n_rev, one_sided_scale(scipy.fft.rfft(a, axis=-1), n)


def envelope_from_rfft(b: NDArray[np.float64], z: NDArray[np.complex128], *, spec: NDArray | None = None,
                       out: NDArray | None = None, square: NDArray | None = None) -> NDArray[np.float64]:
    """Envelope ``|b + jH(b)|`` of the rows ``b`` from their ``rfft`` ``z`` (last axis; the one implementation).

    The analytic signal's real part is ``b`` and its imaginary part the Hilbert transform
    ``H(b) = irfft(−j·Z)`` with the DC (and, for even ``N``, the Nyquist) line zeroed: the FFT Hilbert
    transform of ``scipy.signal.hilbert`` (Marple 1999; checked against it in the tests), the record treated as
    periodic, as the order-domain records are. Reusing the forward transform of the spectral features and a
    real inverse transform, it takes 0.28 ms against 0.71 ms for ``abs(scipy.signal.hilbert(b))`` (2.5x, the
    four FSB rows of a scenario; ``benchmarks/bench_features.py``,
    docs/benchmarks.md#hand-written-kernels-against-library-calls) and spares importing
    ``scipy.signal`` (≈ 0.9 s). ``spec``, ``out``, ``square``: optional scratch arrays (shapes of ``z``, ``b``, ``b``).
    """
    n = b.shape[-1]
    y = np.multiply(z, -1j, out=spec)
    y[..., 0] = 0.0
    if n % 2 == 0:
        y[..., -1] = 0.0
    e = np.fft.irfft(y, n=n, axis=-1, out=out)
    e *= e
    e += np.multiply(b, b, out=square)
    return np.sqrt(e, out=e)


def envelope(x: ArrayLike) -> NDArray[np.float64]:
    """Envelope ``|x + jH(x)|`` of the analytic signal, along the last axis (:func:`envelope_from_rfft`).

    Used on FSB for NB4 (docs/model.md §7, F35–F36).
    """
    a = np.asarray(x, dtype=float)
    if a.ndim < 1 or a.shape[-1] < 2:
        raise InputError("x", "needs at least 2 samples along its last axis")
    return envelope_from_rfft(a, np.fft.rfft(a, axis=-1))
