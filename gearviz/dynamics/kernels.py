"""Matrix-exponential kernels of the fast solver (docs/dynamics.md §4.1, step 3): a batched Padé-13 scaling and
squaring exponential, the Van Loan block exponential of the first-order response to a stiffness ramp within a step,
the augmented system and the Chebyshev interpolation of the step matrices in the step-mean stiffness.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .model import _NA, _NX, state_space
from .parameters import DynamicsParams, record_grid

__all__ = ["interpolation_error"]


_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152
_LEVELS = 12          # binary sub-step levels dt/2^j, j = 0 … 12: jumps are placed to within dt/2^13


def _pade13(A: NDArray[np.float64]) -> NDArray[np.float64]:
    """Padé-13 approximant of exp for a stack of matrices of 1-norm ≤ θ13 (Higham 2005)."""
    b = _PADE13
    ident = np.eye(A.shape[-1])
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * ident)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * ident
    return np.linalg.solve(V - U, V + U)


def _scaling_power(X: NDArray[np.float64]) -> int:
    """Squarings needed to bring the largest 1-norm of the stack below θ13."""
    norm = float(np.abs(X).sum(axis=-2).max())
    return max(0, int(math.ceil(math.log2(norm / _THETA13)))) if norm > _THETA13 else 0


def _expm_batch(X: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp of a stack of square matrices (n, d, d): Padé-13 scaling and squaring (Higham 2005).

    One scaling exponent for the whole batch (the largest needed; over-scaling costs a squaring, not
    accuracy), so every operation is a single batched BLAS call.
    """
    if X.shape[0] == 0:
        return X.copy()
    s = _scaling_power(X)
    R = _pade13(X / 2.0**s)
    for _ in range(s):
        R = R @ R
    return R


def _expm_van_loan(F: NDArray[np.float64], F1: NDArray[np.float64], h: float, scale: NDArray[np.float64],
                   levels: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``E = e^{Fτ}``, ``W0 = ∫_0^τ e^{(τ−t)F} F1 e^{tF} dt``, ``W1 = ∫_0^τ t e^{(τ−t)F} F1 e^{tF} dt``
    for ``τ = h/2^j``, j = 0 … ``levels``; arrays (levels + 1, n, d, d) for the stack F (n, d, d).

    These are the blocks of ``expm([[F, F1, 0], [0, F, I], [0, 0, F]]·τ)`` (Van Loan 1978). Padé-13 runs
    on the scaled 3d × 3d matrix at ``τ = h/2^s`` (s ≥ ``levels``), the squarings on the blocks only,
    ``E(2τ) = E²``, ``W0(2τ) = E W0 + W0 E``, ``W1(2τ) = E W1 + (τ W0 + W1) E`` (five d × d products
    instead of one 3d × 3d), and their last ``levels + 1`` stages are the levels. ``scale`` (powers of
    two) balances the state units.
    """
    n, d, _ = F.shape
    sc = scale
    Fb = F / sc[None, :, None] * sc[None, None, :]
    F1b = F1 / sc[:, None] * sc[None, :]
    Z = np.zeros((n, 3 * d, 3 * d))
    for i in range(3):
        Z[:, i * d:(i + 1) * d, i * d:(i + 1) * d] = Fb * h
    Z[:, :d, d:2 * d] = F1b * h
    Z[:, d:2 * d, 2 * d:] = np.eye(d) * h
    s = max(_scaling_power(Z), levels)
    tau = h / 2.0**s
    R = _pade13(Z / 2.0**s)
    E, W0, W1 = R[:, :d, :d], R[:, :d, d:2 * d], R[:, :d, 2 * d:]
    out_E, out_0, out_1 = [], [], []
    for i in range(s + 1):
        if i >= s - levels:      # τ = h/2^(s−i): level j = s − i
            out_E.append(E)
            out_0.append(W0)
            out_1.append(W1)
        if i == s:
            break
        W0E = W0 @ E
        W1 = E @ W1 + tau * W0E + W1 @ E
        W0 = E @ W0 + W0E
        E = E @ E
        tau *= 2.0
    un = sc[None, None, :, None] / sc[None, None, None, :]
    # stages were collected from the finest level up: reverse so that index j is τ = h/2^j
    return (np.stack(out_E[::-1]) * un, np.stack(out_0[::-1]) * un, np.stack(out_1[::-1]) * un)


class _System:
    """Augmented LTV system ``z = (x, 1)``, ``ż = (F0 + k·F1) z`` with F0 = [[A0, b], [0, 0]], F1 = [[dA, 0], [0, 0]].

    Holds a power-of-two diagonal balancing of the state units used inside the exponentials.
    """

    def __init__(self, params: DynamicsParams, kbar: float, dt: float) -> None:
        from scipy.linalg import matrix_balance

        A0, dA, b = state_space(params, kbar)
        self.F0 = np.zeros((_NA, _NA))
        self.F0[:_NX, :_NX], self.F0[:_NX, _NX] = A0, b
        self.F1 = np.zeros((_NA, _NA))
        self.F1[:_NX, :_NX] = dA
        X = (self.F0 + kbar * self.F1) * dt
        X[_NX, _NX] = 1.0                      # keep the input column in the balancing
        _, (sc, _) = matrix_balance(X, permute=False, separate=True)
        self.scale = np.asarray(sc, dtype=float)

    def expm(self, k: NDArray[np.float64], h: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """``expm(F(k)·h)`` for a stack of k (and h), balanced; last row set to exactly [0 … 0 1]."""
        k = np.asarray(k, dtype=float).ravel()
        hh = np.broadcast_to(np.asarray(h, dtype=float), k.shape)[:, None, None]
        sc = self.scale
        X = (self.F0[None] + k[:, None, None] * self.F1[None]) * hh
        E = _expm_batch(X / sc[None, :, None] * sc[None, None, :]) * sc[None, :, None] / sc[None, None, :]
        E[:, _NX, :] = 0.0
        E[:, _NX, _NX] = 1.0
        return E

    def expm_with_slope(self, k: NDArray[np.float64], h: float, levels: int = 0
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``E = expm(F(k) τ)`` and the first-order response ``D`` to a linear stiffness ramp in the step,
        for ``τ = h/2^j``, j = 0 … ``levels``: arrays (levels + 1, n, 11, 11).

        For ``k_t(t) = k + s·(t − τ/2)`` on [0, τ], variation of constants gives, exactly to first
        order in s, ``Φ = E + s ∫_0^τ (t − τ/2) e^{(τ−t)F} F1 e^{tF} dt = E + s (W1 − τ W0/2)``
        (:func:`_expm_van_loan`). With the step's first moment ``m = ∫ (t − τ/2) k_t dt = s τ³/12``:
        ``Φ = E + m·D``, ``D = 12 (W1 − τ W0/2)/τ³``. Unlike a Magnus expansion this stays accurate when
        ``‖F‖τ ≫ 1`` (the coupling modes here: ~10³ at 10 µs).
        """
        k = np.asarray(k, dtype=float).ravel()
        F = self.F0[None] + k[:, None, None] * self.F1[None]
        E, W0, W1 = _expm_van_loan(F, self.F1, h, self.scale, levels)
        tau = (h / 2.0 ** np.arange(levels + 1))[:, None, None, None]
        Dm = 12.0 * (W1 - 0.5 * tau * W0) / tau**3
        E[..., _NX, :] = 0.0
        E[..., _NX, _NX] = 1.0
        Dm[..., _NX, :] = 0.0
        return E, Dm


def _cheb_nodes(n: int) -> NDArray[np.float64]:
    """Chebyshev points of the first kind on [−1, 1], from 1 down: ``chebpts1(n)[::-1]`` to round-off (tested).

    Kept as the defining cosine rather than ``numpy.polynomial.chebyshev.chebpts1`` (a sine, 1 ulp apart): the
    node round-off reaches the records at ~1e-16 and flips the sign of features that are zero by symmetry
    (e.g. FSB skewness), reordering the tail of the ranking; the cost is nil either way
    (docs/validation.md#dynamics).
    """
    return np.cos(np.pi * (np.arange(n) + 0.5) / n)


class _Interpolant:
    """Step matrices ``Φ(k̄, m) = E(k̄) + m·D(k̄)`` of length dt/2^j, Chebyshev-interpolated in k̄.

    ``E(k̄) = expm(F(k̄)·τ)`` is exact for the step-mean stiffness k̄; ``m = ∫ (t − t_c) k_t dt`` is the
    first moment of k_t about the step centre and ``D`` the exact first-order response to the linear
    part of k_t within the step (:meth:`_System.expm_with_slope`); ``slope=False`` drops it. Level
    j = 0 is the sample step; the finer levels (from the same squaring chain, free) build the
    sub-steps between a step edge and a stiffness jump.

    Accuracy is checked on every build: E is computed directly at three stiffnesses (both ends of
    the interval, where the interpolation error peaks, and between the two middle nodes); while the
    largest entrywise error, relative to the entry's largest magnitude, exceeds ``tol`` the node
    count grows by half (up to 48).
    """

    def __init__(self, system: _System, dt: float, klo: float, khi: float, n_nodes: int, slope: bool,
                 levels: int = 0, tol: float = 1e-10) -> None:
        if khi - klo < 1e-9 * max(abs(khi), 1.0):
            mid = 0.5 * (klo + khi)
            half = max(1e-6 * abs(mid), 1.0)
            klo, khi = mid - half, mid + half
        self.klo, self.khi, self.slope, self.levels = klo, khi, slope, levels
        n = n_nodes
        while True:
            E0 = self._build(system, dt, n)
            x = _cheb_nodes(n)
            x_chk = np.array([1.0, -1.0, 0.5 * (x[n // 2 - 1] + x[n // 2])])   # both ends, the middle
            k_chk = self._k_of(x_chk)
            exact = system.expm(k_chk, dt)
            ref = np.abs(E0).max(axis=0)
            err = float((np.abs(self(k_chk) - exact) / np.where(ref > 0, ref, 1.0)[None]).max())
            if err <= tol or n >= 48:
                break
            n = min(48, int(math.ceil(1.5 * n)))
        self.check_error = err

    def _k_of(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return 0.5 * (self.klo + self.khi) + 0.5 * (self.khi - self.klo) * x

    def _build(self, system: _System, dt: float, n: int) -> NDArray[np.float64]:
        x = _cheb_nodes(n)
        E, Dm = system.expm_with_slope(self._k_of(x), dt, self.levels)      # (levels + 1, n, 11, 11)
        Vinv = np.linalg.inv(np.polynomial.chebyshev.chebvander(x, n - 1))
        cE = Vinv[None] @ E.reshape(self.levels + 1, n, -1)
        if self.slope:       # Φ = [V, m·V] @ [cE; cD]
            self.coef = np.concatenate([cE, Vinv[None] @ Dm.reshape(self.levels + 1, n, -1)], axis=1)
        else:
            self.coef = cE
        self.n = n
        return E[0]

    def levels_at(self, k: NDArray[np.float64], m: NDArray[np.float64], level: NDArray[np.int64]
                  ) -> NDArray[np.float64]:
        """Sub-step matrices of mixed levels (one Chebyshev basis, one product per level)."""
        x = (2.0 * np.asarray(k, dtype=float) - (self.klo + self.khi)) / (self.khi - self.klo)
        V = np.polynomial.chebyshev.chebvander(x, self.n - 1)
        if self.slope:
            V = np.concatenate([V, np.asarray(m, dtype=float)[:, None] * V], axis=1)
        out = np.empty((x.size, _NA * _NA))
        for lev in np.unique(level):
            sel = level == lev
            out[sel] = V[sel] @ self.coef[int(lev)]
        E = out.reshape(-1, _NA, _NA)
        E[:, _NX, :] = 0.0
        E[:, _NX, _NX] = 1.0
        return E

    def __call__(self, k: NDArray[np.float64], m: NDArray[np.float64] | None = None,
                 level: int = 0) -> NDArray[np.float64]:
        x = (2.0 * np.asarray(k, dtype=float) - (self.klo + self.khi)) / (self.khi - self.klo)
        V = np.polynomial.chebyshev.chebvander(x, self.n - 1)
        if self.slope:
            mm = np.zeros_like(x) if m is None else np.asarray(m, dtype=float)
            V = np.concatenate([V, mm[:, None] * V], axis=1)
        E = (V @ self.coef[level]).reshape(-1, _NA, _NA)
        E[:, _NX, :] = 0.0
        E[:, _NX, _NX] = 1.0
        return E

_CONTROLLER: Any = None


def _single_thread() -> Any:
    """Context manager pinning BLAS to one thread (threadpoolctl, controller cached)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")

def interpolation_error(params: DynamicsParams, kbar: float, klo: float, khi: float, n_nodes: int = 8,
                        n_check: int = 41) -> tuple[float, float]:
    """Max relative error of the Chebyshev interpolation of E(k̄) and D(k̄) over [klo, khi] (diagnostic).

    Compares with directly computed matrices (one sample step, the record's rate) at ``n_check``
    stiffnesses; each entry's error is taken relative to the largest magnitude it reaches.
    """
    S, fs = record_grid(params)
    dt = 1.0 / fs
    system = _System(params, kbar, dt)
    with _single_thread():
        interp = _Interpolant(system, dt, klo, khi, n_nodes, True, tol=np.inf)
        k = np.linspace(interp.klo, interp.khi, n_check)
        E, Dm = system.expm_with_slope(k, dt)
        E_i = interp(k, np.zeros(n_check))
        D_i = interp(k, np.ones(n_check)) - E_i
    errs = []
    for exact, approx in ((E[0], E_i), (Dm[0], D_i)):
        ref = np.abs(exact).max(axis=0)
        ref = np.where(ref > 0, ref, 1.0)
        errs.append(float((np.abs(approx - exact) / ref[None]).max()))
    return errs[0], errs[1]
