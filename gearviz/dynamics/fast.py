"""The fast solver: exact discretisation of the linear time-varying model over one revolution, started on the periodic
orbit (docs/dynamics.md §4.1, steps 1–6).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from .kernels import _LEVELS, _Interpolant, _single_thread, _System
from .model import _NA, _NX, _TWO_PI, StiffnessFunction, _eval_kt, _segment_breaks
from .parameters import DynamicsParams, record_grid


class _StiffnessTable:
    """k_t on one revolution with its first two antiderivatives (docs/dynamics.md §4.1, step 2).

    Position is the revolution fraction u = (θ − θ0)/2π ∈ [0, 1]. Nodes are uniform within each smooth
    segment between consecutive jumps; both one-sided values are kept at a jump (duplicated node), and
    k_t is taken piecewise linear between nodes. The revolution mean ``kref`` is subtracted before
    integrating, so the antiderivatives stay small and interval means and moments keep their digits.
    """

    def __init__(self, kt: StiffnessFunction, theta0: float, n_grid: int) -> None:
        breaks = _segment_breaks(kt, theta0)
        a, lengths = breaks[:-1], np.diff(breaks)
        counts = np.maximum(2, np.ceil(lengths * n_grid).astype(int))
        seg = np.repeat(np.arange(a.size), counts + 1)
        first = np.concatenate([[0], np.cumsum(counts + 1)[:-1]])
        last = first + counts
        local = (np.arange(seg.size) - first[seg]) / counts[seg]
        nudge = np.zeros_like(local)
        nudge[first], nudge[last] = 1e-9, -1e-9       # evaluate k_t just inside the segment
        u = a[seg] + lengths[seg] * local
        k = _eval_kt(kt, theta0 + _TWO_PI * (a[seg] + lengths[seg] * (local + nudge)))
        u[last] = a + lengths                          # exact segment ends
        h = np.diff(u)
        h[last[:-1]] = 0.0                             # zero-width link between duplicated nodes
        kref = float(np.sum(0.5 * h * (k[1:] + k[:-1])))   # mean over the revolution (length 1)
        kk = k - kref
        C = np.concatenate([[0.0], np.cumsum(0.5 * h * (kk[1:] + kk[:-1]))])
        D = np.concatenate([[0.0], np.cumsum(C[:-1] * h + h * h * (2.0 * kk[:-1] + kk[1:]) / 6.0)])
        self.u, self.k, self.kk, self.C, self.D, self.kref = u, k, kk, C, D, kref
        self.jumps_u = breaks[1:-1]

    def _integrals(self, u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """K(u) = ∫_0^u (k − kref) and G(u) = ∫_0^u K, for u ∈ [0, 1]."""
        uu, kk = self.u, self.kk
        i = np.clip(np.searchsorted(uu, u, side="right") - 1, 0, uu.size - 2)
        h = uu[i + 1] - uu[i]
        s = u - uu[i]
        m = np.divide(kk[i + 1] - kk[i], h, out=np.zeros_like(h), where=h > 0)
        K = self.C[i] + s * (kk[i] + 0.5 * m * s)
        G = self.D[i] + s * (self.C[i] + s * (0.5 * kk[i] + m * s / 6.0))
        return K, G

    def mean_and_moment(self, ua: NDArray[np.float64], ub: NDArray[np.float64]
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean of k_t over [ua, ub] ⊂ [0, 1] and its first moment ∫ (u − (ua + ub)/2) k du."""
        Ka, Ga = self._integrals(ua)
        Kb, Gb = self._integrals(ub)
        h = ub - ua
        return self.kref + (Kb - Ka) / h, 0.5 * h * (Ka + Kb) - (Gb - Ga)


@lru_cache(maxsize=32)
def _cached_table(kt: StiffnessFunction, theta0: float, n_grid: int) -> _StiffnessTable:
    return _StiffnessTable(kt, theta0, n_grid)


def _stiffness_table(kt: StiffnessFunction, theta0: float, n_grid: int) -> _StiffnessTable:
    """The stiffness table, cached for value-hashable stiffness objects (frozen dataclasses such as
    :class:`gearviz.stiffness.MeshStiffness`); objects hashed by identity are re-tabulated every call,
    since they may have changed."""
    if type(kt).__hash__ not in (None, object.__hash__):
        try:
            return _cached_table(kt, theta0, n_grid)
        except TypeError:       # unhashable contents
            pass
    return _StiffnessTable(kt, theta0, n_grid)

def _upsweep(M: NDArray[np.float64]) -> tuple[list[NDArray[np.float64]], NDArray[np.float64]]:
    """Pairwise products of x_{n+1} = M_n x_n up a binary tree; returns the levels and M_{N−1}⋯M_0."""
    levels = []
    cur = M
    eye = np.eye(M.shape[1])[None]
    while cur.shape[0] > 1:
        if cur.shape[0] % 2:
            cur = np.concatenate([cur, eye])
        levels.append(cur)
        cur = cur[1::2] @ cur[0::2]
    return levels, cur[0]


def _downsweep(levels: list[NDArray[np.float64]], x0: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """States x_0 … x_{n−1} from the tree of :func:`_upsweep` and the initial state x0."""
    x = x0[None, :]
    for lev in reversed(levels):
        m = lev.shape[0] // 2
        x = x[:m]
        nxt = np.empty((2 * m, x.shape[1]))
        nxt[0::2] = x
        nxt[1::2] = (lev[0::2] @ x[:, :, None])[:, :, 0]
        x = nxt
    return x[:n]


def _revolution_matrices(table: _StiffnessTable, system: _System, S: int, T1: float, n_nodes: int,
                         slope: bool = True) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """The S augmented step matrices of one revolution (docs/dynamics.md §4.1, steps 2–3)."""
    dt = T1 / S
    edges = np.arange(S + 1) / S
    Q = 2**_LEVELS
    # jumps strictly inside a step, placed on the sub-step grid dt/2^L (≤ dt/2^(L+1), 1.2 ns at 10 µs)
    jq = np.round(table.jumps_u * S * Q).astype(np.int64)
    jstep, joff = jq // Q, jq % Q
    inside = (joff > 0) & (jstep < S)
    jstep, joff = jstep[inside], joff[inside]
    split = np.unique(jstep)

    kmean, mom = table.mean_and_moment(edges[:-1], edges[1:])
    plain = np.ones(S, dtype=bool)
    plain[split] = False
    kp = kmean[plain] if plain.any() else kmean
    interp = _Interpolant(system, dt, float(kp.min()), float(kp.max()), n_nodes, slope, levels=_LEVELS)
    M = interp(kmean, mom * T1 * T1)          # m = ∫ (t − t_c) k dt with t = u·T1; split steps replaced below

    if split.size:
        # sub-steps of each split step, in time order: the pieces between its edges and its jumps,
        # each written as a sum of binary lengths dt/2^j (largest first) — every sub-step then has an
        # interpolated matrix of its own level, with its own mean stiffness and moment
        pts = np.unique(np.concatenate([jstep * Q + joff, split * Q, (split + 1) * Q]))
        lo, hi = pts[:-1], pts[1:]
        keep = np.isin(lo // Q, split) & (hi <= (lo // Q + 1) * Q)
        lo, length = lo[keep], (hi - lo)[keep]
        j = np.arange(_LEVELS + 1)
        bits = (length[:, None] >> (_LEVELS - j)[None, :]) & 1                # (pieces, levels)
        sub_len = bits * (1 << (_LEVELS - j))[None, :]
        sub_lo = lo[:, None] + np.cumsum(sub_len, axis=1) - sub_len
        on = bits.astype(bool)
        s_lo, s_len = sub_lo[on], sub_len[on]                                  # row-major: time order
        s_level = np.broadcast_to(j[None, :], bits.shape)[on]
        km, pm = table.mean_and_moment(s_lo / (Q * S), (s_lo + s_len) / (Q * S))
        Phi = interp.levels_at(km, pm * T1 * T1, s_level)
        # product of each split step's sub-steps (later ones on the left), pairwise up a tree
        owner = s_lo // Q
        steps, start, count = np.unique(owner, return_index=True, return_counts=True)
        C = int(count.max())
        R = np.broadcast_to(np.eye(_NA), (steps.size, C, _NA, _NA)).copy()
        row = np.repeat(np.arange(steps.size), count)
        R[row, np.arange(owner.size) - start[row]] = Phi
        while R.shape[1] > 1:
            if R.shape[1] % 2:
                R = np.concatenate([R, np.broadcast_to(np.eye(_NA), (steps.size, 1, _NA, _NA))], axis=1)
            R = R[:, 1::2] @ R[:, 0::2]
        M[steps] = R[:, 0]
    info = {"k_interval": (interp.klo, interp.khi), "n_nodes": interp.n, "interp_check_error": interp.check_error,
            "n_split_steps": int(split.size), "dt": dt}
    return M, info

def _periodic_start(M_total: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """x0 with x0 = Φ x0 + c for the one-period map [[Φ, c], [0, 1]]; spectral radius of Φ."""
    Phi, c = M_total[:_NX, :_NX], M_total[:_NX, _NX]
    rho = float(np.abs(np.linalg.eigvals(Phi)).max())
    if not rho < 1.0 - 1e-6:
        raise InputError("zeta", f"the system has no unique attracting periodic steady state (spectral "
                                    f"radius of the one-revolution map {rho:.9g}, must be below 1 − 1e-6); add "
                                    f"damping (c1, c2, cp, cg, zeta)")
    x0 = np.linalg.solve(np.eye(_NX) - Phi, c)
    return np.concatenate([x0, [1.0]]), rho


def _fast(kt: StiffnessFunction, kbar: float, p: DynamicsParams, *, tile: bool, n_nodes: int, k_grid: int,
          slope: bool = True, internal_rate: float = 100e3) -> tuple[NDArray[np.float64], dict[str, Any]]:
    S, fs = record_grid(p)
    q = max(1, int(math.ceil(internal_rate / fs * (1.0 - 1e-3))))    # internal steps per output sample (0.1 % slack)
    T1 = 1.0 / p.f_shaft
    table = _stiffness_table(kt, p.theta0, k_grid)
    with _single_thread():
        system = _System(p, kbar, 1.0 / (q * fs))
        M, info = _revolution_matrices(table, system, S * q, T1, n_nodes, slope)
        if q > 1:   # compose the q internal steps of every output sample
            Mq = M.reshape(S, q, _NA, _NA)
            M = Mq[:, 0].copy()
            for j in range(1, q):
                M = Mq[:, j] @ M
        levels, total = _upsweep(M)
        x0, rho = _periodic_start(total)
        if tile:
            X = _downsweep(levels, x0, S)
            end = total @ x0
            X = np.tile(X, (p.n_rev, 1))
        else:
            levels, total_all = _upsweep(np.tile(M, (p.n_rev, 1, 1)))
            X = _downsweep(levels, x0, S * p.n_rev)
            end = total_all @ x0
    info.update(internal_steps_per_sample=q, spectral_radius_per_rev=rho,
                periodicity_defect=float(np.abs(end[:_NX] - x0[:_NX]).max() / np.abs(x0[:_NX]).max()))
    return X[:, :_NX], info
