"""Dynamic model of the gear pair (docs/model.md §5, paper Eqs. 11–18 with the resolved mesh damping Eq. 21).

The model, its coordinates, sign convention and both solvers are described in ``docs/dynamics.md``. One module per
part: :mod:`.parameters` (the schema and the frozen snapshot), :mod:`.model` (the state-space form and the record),
:mod:`.kernels` (matrix exponentials and their interpolation), :mod:`.fast` (the exact discretisation) and
:mod:`.reference` (``solve_ivp``); :func:`simulate` here chooses between the solvers.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, check_int, check_range
from ..params import check_param
from .fast import _fast
from .kernels import interpolation_error
from .model import _NX, _TWO_PI, STATE_NAMES, STATE_UNITS, DynamicsResult, StiffnessFunction, _readonly, state_space, static_state
from .parameters import MAX_RECORD_SAMPLES, DynamicsConfig, DynamicsParams, record_grid
from .reference import _reference

__all__ = [
    "MAX_RECORD_SAMPLES",
    "STATE_NAMES",
    "STATE_UNITS",
    "StiffnessFunction",
    "DynamicsConfig",
    "DynamicsParams",
    "DynamicsResult",
    "simulate",
    "state_space",
    "static_state",
    "record_grid",
    "interpolation_error",
]


def _check_kt(kt: Any) -> None:
    if not callable(kt):
        raise InputError("kt", "mesh stiffness must be callable, kt(theta) -> k_t [N/m]")
    if not hasattr(kt, "jump_angles"):
        raise InputError("kt", "mesh stiffness must provide jump_angles (angles of its discontinuities)")

def simulate(kt: StiffnessFunction, kbar: float, params: DynamicsParams, method: str | None = None,
             solver: str | None = None, *, x0: NDArray[np.float64] | None = None, tile: bool = True,
             n_nodes: int = 8, k_grid: int = 32768, rtol: float = 1e-10,
             ref_k_grid: int | None = 65536, step_model: str = "linear",
             internal_rate: float = 100e3) -> DynamicsResult:
    """Steady-state record of the gear-pair dynamics (docs/model.md §5, Eqs. 11–18, 21).

    Parameters
    ----------
    kt
        Mesh stiffness: ``kt(theta)`` [N/m] at pinion angles θ [rad], 2π-periodic, vectorised, with
        ``kt.jump_angles`` (sorted angles in [0, 2π) of its discontinuities). Evaluated once per call
        on ``k_grid`` angles of one revolution (fast; the table is cached for value-hashable objects
        such as :class:`gearviz.stiffness.MeshStiffness`) or ``ref_k_grid`` angles (reference).
    kbar
        Mean healthy mesh stiffness k̄ [N/m] of the resolved mesh damping c_t = 2ζ√(m_e/k̄)·k_t.
    params
        :class:`DynamicsParams`.
    method
        ``"fast"`` (exact discretisation, milliseconds) or ``"reference"`` (solve_ivp, seconds);
        default ``params.method``.
    solver
        solve_ivp method of the reference, ``"BDF"`` or ``"Radau"``; default ``params.solver``.
    x0
        Initial state (10,) of the reference solver; default: the periodic steady-state start of the
        fast solver's monodromy map. Ignored by the fast solver.
    tile
        Fast solver: compute one revolution and repeat it (exact for the periodic steady state); False
        chains all revolutions through the recurrence.
    n_nodes
        Initial number of Chebyshev nodes of the step-matrix interpolation in k (fast); raised
        automatically until a direct check meets 1e-10 (8 reach the 1e-12 round-off floor for the
        defaults, over k ∈ [0, 2e9] N/m at fs ≥ 20 kHz; 6 kHz needs 16).
    k_grid
        Stiffness table points per revolution for the step means and moments (fast), ≥ 64. The
        default, ~10 per 10 µs step, matters for pitted curves (square-root kinks at the pit edges):
        severe level at 100 kHz, error 5e-5 with 16384, 1.8e-5 with 32768, 1.5e-5 with 65536.
    step_model
        Fast: ``"linear"`` (default) adds the exact first-order response to the linear part of k_t
        within each step (error ~2e-6 of the fluctuation at 100 kHz on the real curve); ``"mean"``
        uses the step-mean stiffness only (second order, ~2e-4 there; exact for a piecewise-constant
        k_t). Kept for comparison.
    internal_rate
        Fast: the exact discretisation steps at the smallest whole multiple q of the record rate that
        reaches ``internal_rate`` [Hz] (q = 1 at the default 100 kHz); the q steps of a sample are
        composed, so only the record's states are formed. Within-step stiffness variation makes
        steps much longer than 10 µs inaccurate (1.4e-2 at 20 kHz on the severe curve with q = 1).
    rtol
        Relative tolerance of the reference solver (absolute tolerances scale with it per state).
    ref_k_grid
        Reference: k_t is read from one cubic spline per smooth segment through ``ref_k_grid`` points
        per revolution (a real stiffness costs ~1 ms per scalar evaluation, and solve_ivp evaluates
        it ~10⁵ times); None calls ``kt`` directly at every right-hand-side evaluation.

    Returns
    -------
    DynamicsResult
        Steady-state record: ``t``, ``theta``, ``y1`` (total), ``states`` (see :class:`DynamicsResult`).

    Raises
    ------
    InputError
        Bad parameters (see :class:`DynamicsParams`), a bad stiffness function, or a system without a
        unique attracting periodic steady state.
    """
    t_start = time.perf_counter()
    if not isinstance(params, DynamicsParams):
        raise InputError("params", f"must be a DynamicsParams, got {type(params).__name__}")
    method = params.method if method is None else method
    solver = params.solver if solver is None else solver
    method = check_param(DynamicsConfig, "method", method)
    solver = check_param(DynamicsConfig, "solver", solver)
    kbar = check_range("kbar", kbar, 0.0, None, lo_open=True, unit=" N/m")
    n_nodes = check_int("n_nodes", n_nodes, 2, 64)
    k_grid = check_int("k_grid", k_grid, 64, 2**22)
    rtol = check_range("rtol", rtol, 1e-14, 1e-3)
    internal_rate = check_range("internal_rate", internal_rate, 1.0, 1e8, unit=" Hz")
    if ref_k_grid is not None:
        ref_k_grid = check_int("ref_k_grid", ref_k_grid, 64, 2**24)
    if step_model not in ("linear", "mean"):
        raise InputError("step_model", f"must be 'linear' or 'mean', got {step_model!r}")
    _check_kt(kt)
    S, fs = record_grid(params)
    N = S * params.n_rev
    if method == "fast":
        X, info = _fast(kt, kbar, params, tile=tile, n_nodes=n_nodes, k_grid=k_grid,
                        slope=step_model == "linear", internal_rate=internal_rate)
        solver_name = "exact-discretisation"
    else:
        if x0 is None:
            Xf, _ = _fast(kt, kbar, params, tile=True, n_nodes=n_nodes, k_grid=k_grid,
                          slope=step_model == "linear", internal_rate=internal_rate)
            x0 = Xf[0]
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.shape != (_NX,) or not np.all(np.isfinite(x0)):
            raise InputError("x0", f"initial state must be {_NX} finite numbers ({', '.join(STATE_NAMES)})")
        X, info = _reference(kt, kbar, params, solver, x0, rtol, ref_k_grid)
        solver_name = solver
    t = np.arange(N) / fs
    theta = params.theta0 + _TWO_PI * np.arange(N) / S
    info["wall_time"] = time.perf_counter() - t_start
    return DynamicsResult(
        t=_readonly(t), theta=_readonly(theta), y1=_readonly(X[:, 0].copy()), states=_readonly(X),
        state_names=STATE_NAMES, fs=fs, fs_requested=params.fs, samples_per_rev=S, n_rev=params.n_rev,
        f_shaft=params.f_shaft, f_mesh=params.f_mesh, y1_static=params.static_y1, method=method,
        solver=solver_name, params=params, info=info,
    )
