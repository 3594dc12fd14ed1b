"""The reference solver: :func:`scipy.integrate.solve_ivp` (BDF or Radau) on the same deviation equations, piecewise
between stiffness jumps (docs/dynamics.md §4.2); the oracle the fast solver is tested against.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .model import _NX, _TWO_PI, StiffnessFunction, _eval_kt, _segment_breaks, state_space, static_state
from .parameters import DynamicsParams, record_grid


class _SplineTable:
    """k_t on one revolution as one cubic spline per smooth segment (reference solver's k_t source).

    Segments are those of :class:`_StiffnessTable` (between consecutive jumps and the revolution start);
    ``n_grid`` points per revolution, at least 8 per segment, not-a-knot end conditions.
    """

    def __init__(self, kt: StiffnessFunction, theta0: float, n_grid: int) -> None:
        from scipy.interpolate import CubicSpline

        self.breaks = _segment_breaks(kt, theta0)
        us, ues = [], []
        for a, c in zip(self.breaks[:-1], self.breaks[1:], strict=True):
            n = max(8, int(math.ceil((c - a) * n_grid)))
            u = a + (c - a) * np.arange(n + 1) / n
            ue = u.copy()
            ue[0], ue[-1] = a + 1e-9 * (c - a), c - 1e-9 * (c - a)     # just inside the segment
            us.append(u)
            ues.append(ue)
        k = _eval_kt(kt, theta0 + _TWO_PI * np.concatenate(ues))      # one call for the whole revolution
        parts = np.split(k, np.cumsum([u.size for u in us])[:-1])
        self.splines = [CubicSpline(u, kk) for u, kk in zip(us, parts, strict=True)]

def _reference(kt: StiffnessFunction, kbar: float, p: DynamicsParams, solver: str, x0: NDArray[np.float64],
               rtol: float, ref_k_grid: int | None) -> tuple[NDArray[np.float64], dict[str, Any]]:
    from scipy.integrate import solve_ivp

    S, fs = record_grid(p)
    N = S * p.n_rev
    T1 = 1.0 / p.f_shaft
    t_samp = np.arange(N) / fs
    t_end = t_samp[-1]
    A0, dA, b = state_space(p, kbar)
    th0 = p.theta0
    table = _SplineTable(kt, th0, ref_k_grid) if ref_k_grid is not None else None
    breaks = _segment_breaks(kt, th0)
    # pieces: every segment of every revolution, cut at the last sample
    tk = ((np.arange(p.n_rev)[:, None] + breaks[None, :-1]) * T1).ravel()
    seg_of = np.tile(np.arange(breaks.size - 1), p.n_rev)
    rev_of = np.repeat(np.arange(p.n_rev), breaks.size - 1)
    inside = tk < t_end
    tk, seg_of, rev_of = tk[inside], seg_of[inside], rev_of[inside]
    knots = np.append(tk, t_end)
    # per-state absolute tolerance: rtol × the state's static magnitude (velocities: × 2π f_mesh)
    xs = static_state(p, kbar)
    pos = np.abs(xs[:5])
    pos = np.maximum(pos, 1e-3 * pos.max())
    atol = rtol * np.concatenate([pos, pos * _TWO_PI * p.f_mesh])
    out = np.empty((N, _NX))
    x = np.asarray(x0, dtype=float)[:_NX].copy()
    nfev = njev = nlu = 0
    for i in range(tk.size):
        a, c = knots[i], knots[i + 1]
        s, r = int(seg_of[i]), int(rev_of[i])
        ua, uc = breaks[s], breaks[s + 1]
        lo, hi = ua + 1e-9 * (uc - ua), uc - 1e-9 * (uc - ua)     # stay on the segment's own side

        if table is not None:
            spline = table.splines[s]

            def kval(t: float, lo: float = lo, hi: float = hi, r: int = r, spline: Any = spline) -> float:
                return float(spline(min(max(t * p.f_shaft - r, lo), hi)))
        else:
            def kval(t: float, lo: float = lo, hi: float = hi, r: int = r) -> float:
                u = min(max(t * p.f_shaft - r, lo), hi)
                return float(np.asarray(kt(np.array([th0 + _TWO_PI * u])), dtype=float).ravel()[0])

        def fun(t: float, y: NDArray[np.float64], kval: Callable[[float], float] = kval) -> NDArray[np.float64]:
            return A0 @ y + kval(t) * (dA @ y) + b

        def jac(t: float, y: NDArray[np.float64], kval: Callable[[float], float] = kval) -> NDArray[np.float64]:
            return A0 + kval(t) * dA

        i0, i1 = np.searchsorted(t_samp, [a, c], side="left")
        t_eval = t_samp[i0:i1]
        if t_eval.size == 0 or t_eval[-1] < c:
            t_eval = np.append(t_eval, c)
        sol = solve_ivp(fun, (a, c), x, method=solver, t_eval=t_eval, rtol=rtol, atol=atol, jac=jac,
                        max_step=1.0 / fs)
        if not sol.success:
            raise RuntimeError(f"reference solver failed on [{a:.6g}, {c:.6g}] s: {sol.message}")
        out[i0:i1] = sol.y[:, : i1 - i0].T
        x = sol.y[:, -1].copy()
        nfev += sol.nfev
        njev += sol.njev
        nlu += sol.nlu
    out[-1] = x
    return out, {"nfev": nfev, "njev": njev, "nlu": nlu, "pieces": int(tk.size), "rtol": rtol,
                 "ref_k_grid": ref_k_grid}
