"""The state-space model of the gear pair in deviation coordinates (docs/dynamics.md §1–§3, paper Eqs. 11–18 with the
resolved mesh damping Eq. 21): the states, ``ẋ = (A0 + k_t·dA/dk) x + b``, its static equilibrium, the stiffness
function the solvers take, and the record they return.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, check_range
from .parameters import DynamicsParams

__all__ = ["STATE_NAMES", "STATE_UNITS", "StiffnessFunction", "DynamicsResult", "state_space", "static_state"]


STATE_NAMES: tuple[str, ...] = ("y1", "y2", "p1", "p2", "pm", "y1_dot", "y2_dot", "p1_dot", "p2_dot", "pm_dot")
"""Names of the ten states: line-of-action displacements [m], angle deviations from nominal rotation
[rad] (pinion, gear, motor), and their time derivatives."""

STATE_UNITS: tuple[str, ...] = ("m", "m", "rad", "rad", "rad", "m/s", "m/s", "rad/s", "rad/s", "rad/s")

_NX = 10          # states
_NA = _NX + 1     # augmented (constant input as an extra state fixed at 1)
_TWO_PI = 2.0 * math.pi


class StiffnessFunction(Protocol):
    """What :func:`simulate` needs of a mesh stiffness (e.g. :class:`gearviz.stiffness.MeshStiffness`).

    ``kt(theta)`` returns k_t [N/m] at pinion angles θ [rad] (vectorised, 2π-periodic) and
    ``kt.jump_angles`` the sorted angles in [0, 2π) where k_t is discontinuous (smooth in between).
    """

    jump_angles: NDArray[np.float64]

    def __call__(self, theta: NDArray[np.float64]) -> NDArray[np.float64]: ...

def state_space(params: DynamicsParams, kbar: float) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                              NDArray[np.float64]]:
    """``ẋ = (A0 + k_t·dA_dk) x + b`` for the deviation states (docs/model.md §5, Eqs. 11–18, 21).

    Returns
    -------
    A0, dA_dk, b
        10 × 10, 10 × 10 and (10,). ``dA_dk`` is built directly as the outer product of the mesh
        force's direction on the accelerations and its gradient (stiffness and the resolved damping
        ``β k``) — not as ``A(1) − A(0)``, which would lose the mesh damping to cancellation against
        the bearing and coupling terms (docs/model.md §5.5).
    """
    p = params
    kbar = check_range("kbar", kbar, 0.0, None, lo_open=True, unit=" N/m")
    A0 = np.zeros((_NX, _NX))
    A0[np.arange(5), np.arange(5, 10)] = 1.0
    # pinion / gear translation (Eqs. 11, 13)
    A0[5, 0], A0[5, 5] = -p.k1 / p.m1, -p.c1 / p.m1
    A0[6, 1], A0[6, 6] = -p.k2 / p.m2, -p.c2 / p.m2
    # pinion torsion (Eq. 15): kp(pm − p1) + cp(ṗm − ṗ1)
    A0[7, 2], A0[7, 4], A0[7, 7], A0[7, 9] = -p.kp / p.I1, p.kp / p.I1, -p.cp / p.I1, p.cp / p.I1
    # gear torsion (Eq. 17), load angle imposed: −kg p2 − cg ṗ2
    A0[8, 3], A0[8, 8] = -p.kg / p.I2, -p.cg / p.I2
    # motor (Eq. 18)
    A0[9, 2], A0[9, 4], A0[9, 7], A0[9, 9] = p.kp / p.Im, -p.kp / p.Im, p.cp / p.Im, -p.cp / p.Im
    beta = p.mesh_damping_factor(kbar)
    lever = np.array([1.0, -1.0, p.Rb1, -p.Rb2, 0.0])            # ∂(mesh deflection)/∂(y1, y2, p1, p2, pm)
    grad = np.concatenate([lever, beta * lever])                   # F = k (grad · x)
    force_dir = np.zeros(_NX)
    force_dir[5:] = [-1.0 / p.m1, 1.0 / p.m2, -p.Rb1 / p.I1, p.Rb2 / p.I2, 0.0]
    dA = np.outer(force_dir, grad)
    b = np.zeros(_NX)
    b[9] = p.M1 / p.Im
    return A0, dA, b


def static_state(params: DynamicsParams, k: float) -> NDArray[np.float64]:
    """Equilibrium of the deviation equations for a constant mesh stiffness k [N/m] (velocities zero).

    Its y1 is ``−M1/(Rb1 k1)`` for every k; the periodic steady state oscillates about it.
    """
    p = params
    k = check_range("k", k, 0.0, None, lo_open=True, unit=" N/m")
    F = p.M1 / p.Rb1
    y1, y2, p2 = -F / p.k1, F / p.k2, p.Rb2 * F / p.kg
    p1 = (F / k + p.Rb2 * p2 - y1 + y2) / p.Rb1
    pm = p1 + p.M1 / p.kp
    x = np.zeros(_NX)
    x[:5] = [y1, y2, p1, p2, pm]
    return x

@dataclass(frozen=True, eq=False)
class DynamicsResult:
    """A steady-state record of the dynamic model (docs/model.md §5). Arrays are read-only.

    Attributes
    ----------
    t
        Sample times [s], ``t_n = n/fs``, n = 0 … N−1, N = n_rev·samples_per_rev; spans exactly n_rev
        pinion revolutions with the end point ``n_rev/f_shaft`` excluded (periodic record).
    theta
        Nominal pinion angle at each sample, ``θ0 + Ω1 t`` [rad] (the angle k_t was evaluated at):
        covers [θ0, θ0 + 2π n_rev).
    y1
        Pinion displacement along the line of action [m], total (includes the static −M1/(Rb1 k1)).
    states
        All ten states, shape (N, 10), columns :data:`STATE_NAMES` (units :data:`STATE_UNITS`).
    fs, fs_requested
        Sampling rate of the record (S·f_shaft) and the one asked for [Hz].
    samples_per_rev, n_rev, f_shaft, f_mesh
        S, revolutions, pinion and mesh frequencies [Hz].
    y1_static
        −M1/(Rb1 k1) [m], the exact mean of y1 over the periodic steady state.
    method, solver
        How it was computed ("fast"/"reference"; solve_ivp method or "exact-discretisation").
    params
        The :class:`DynamicsParams` used.
    info
        Diagnostics: wall time [s], periodicity defect, solver statistics.
    """

    t: NDArray[np.float64]
    theta: NDArray[np.float64]
    y1: NDArray[np.float64]
    states: NDArray[np.float64]
    state_names: tuple[str, ...]
    fs: float
    fs_requested: float
    samples_per_rev: int
    n_rev: int
    f_shaft: float
    f_mesh: float
    y1_static: float
    method: str
    solver: str
    params: DynamicsParams
    info: Mapping[str, Any] = field(default_factory=dict)

    def state(self, name: str) -> NDArray[np.float64]:
        """One state's time series by name (see :data:`STATE_NAMES`)."""
        if name not in self.state_names:
            raise InputError("state", f"unknown state {name!r}; one of {list(self.state_names)}")
        return self.states[:, self.state_names.index(name)]


def _readonly(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a

def _segment_breaks(kt: StiffnessFunction, theta0: float) -> NDArray[np.float64]:
    """Revolution fractions u ∈ [0, 1] bounding the smooth segments of k_t: 0, the jumps, 1."""
    jumps = np.asarray(getattr(kt, "jump_angles", np.empty(0)), dtype=float).ravel()
    if jumps.size and not np.all(np.isfinite(jumps)):
        raise InputError("kt.jump_angles", "must be finite angles in [0, 2π)")
    u_j = np.mod((jumps - theta0) / _TWO_PI, 1.0)
    inner = np.unique(u_j[(u_j > 1e-13) & (u_j < 1.0 - 1e-13)])
    if inner.size:
        inner = inner[np.concatenate([[True], np.diff(inner) > 1e-13])]
    breaks = np.concatenate([[0.0], inner, [1.0]])
    return breaks


def _eval_kt(kt: StiffnessFunction, theta: NDArray[np.float64]) -> NDArray[np.float64]:
    k = np.asarray(kt(theta), dtype=float).ravel()
    if k.shape != theta.shape:
        raise InputError("kt", f"returned {k.shape} values for {theta.size} angles")
    if not np.all(np.isfinite(k)) or np.any(k < 0):
        raise InputError("kt", "mesh stiffness must be finite and non-negative at every angle")
    return k
