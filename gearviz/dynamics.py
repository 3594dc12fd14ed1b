"""Dynamic model of the gear pair (docs/model.md §5, paper Eqs. 11–18 with the resolved mesh damping Eq. 21).

Model
-----
Five degrees of freedom remain once the load shaft's angle θb is imposed (constant speed, so its
Eq. 16 drops out) and the x direction, which is uncoupled, is left out:

* ``m1 ÿ1 + c1 ẏ1 + k1 y1 = −F``                                   (pinion, line of action)
* ``m2 ÿ2 + c2 ẏ2 + k2 y2 = +F``                                   (gear)
* ``I1 θ̈1 = kp(θm − θ1) + cp(θ̇m − θ̇1) − Rb1 F``                     (pinion torsion)
* ``I2 θ̈2 = Rb2 F − kg(θ2 − θb) − cg(θ̇2 − θ̇b)``                     (gear torsion)
* ``Im θ̈m = M1 − kp(θm − θ1) − cp(θ̇m − θ̇1)``                        (motor)

with the mesh force ``F = F_k + F_c``, ``F_k = k_t (Rb1θ1 − Rb2θ2 + y1 − y2)``,
``F_c = c_t (Rb1θ̇1 − Rb2θ̇2 + ẏ1 − ẏ2)`` and, **Resolved (Eq. 21)**, ``c_t = 2ζ √(m_e/k̄) · k_t``,
``m_e = m1m2/(m1 + m2)``.

Nominal motion and deviation coordinates
----------------------------------------
The load turns at ``Ω2 = 2π f_load`` (θb = Ω2 t), the pinion and the motor nominally at
``Ω1 = Ω2 Z2/Z1``. Every angle is written as nominal rotation plus a deviation:
``θ1 = Ω1 t + p1``, ``θ2 = Ω2 t + p2``, ``θm = Ω1 t + pm``. The nominal motion satisfies the
kinematic condition ``Rb1 Ω1 = Rb2 Ω2`` because meshing gears share one base pitch,
``2π Rb1/Z1 = 2π Rb2/Z2`` (for the default pair ``Rb = mZ cos α0 / 2``, so ``Rb1 Ω1 = m cos α0 Z2 Ω2 / 2
= Rb2 Ω2`` exactly; :class:`DynamicsParams` checks the radii it is given against the tooth counts).
Hence the nominal parts cancel in the mesh deflection, ``Rb1θ1 − Rb2θ2 = Rb1 p1 − Rb2 p2``, and in all
relative rotations, and the deviations obey the same equations with θ replaced by p and θb by 0.
The state is ``x = (y1, y2, p1, p2, pm, ẏ1, ẏ2, ṗ1, ṗ2, ṗm)`` (:data:`STATE_NAMES`).

k_t is evaluated at the *nominal* pinion angle ``θ(t) = θ0 + Ω1 t`` (the deviation p1 is a few µrad),
which makes the model linear time-varying, ``ẋ = A(k_t(t)) x + b`` with ``A(k) = A0 + k · dA/dk``
affine in k (dA/dk is rank one: the mesh force ``k (g_k·x) + β k (g_c·x)``, ``β = 2ζ√(m_e/k̄)``,
acting along ``h = (−1/m1, 1/m2, −Rb1/I1, Rb2/I2, 0)`` on the accelerations).

Sign convention and static deflection
-------------------------------------
The equations are used exactly as printed: a positive mesh force pushes the pinion towards −y.
Averaging the periodic steady state over one revolution (the averages of ẏ, ÿ, ṗ, p̈ vanish) gives
``kp⟨pm − p1⟩ = M1`` (motor equation), ``Rb1⟨F⟩ = M1`` (pinion torsion) and therefore, exactly,
``⟨y1⟩ = −M1/(Rb1 k1) ≈ −0.833 µm`` for the defaults: the pinion sits 0.83 µm on the negative side,
and its vibration is a fluctuation of nanometres about that offset (docs/model.md §5.4).

Solvers
-------
``simulate(..., method="fast")`` (default) — exact discretisation of the LTV system:

1. **Record grid.** ``S = round(fs/f1)`` samples per pinion revolution, ``N = n_rev·S`` in all, at
   ``t_n = n/fs_eff`` with ``fs_eff = S·f1``: the requested fs moves by at most 0.5/S relative
   (1e-6 for the defaults, 3e-4 at 50 kHz), so that the record spans exactly ``n_rev`` revolutions,
   end point excluded (it would repeat sample 0 of the periodic steady state), and shaft order q
   falls on FFT bin n_rev·q. Internally each sample is q ≥ 1 steps of ``dt = 1/(q fs_eff)``, q the
   smallest whole number with ``q fs_eff ≥ internal_rate`` (100 kHz: q = 1 at the default fs).
2. **Stiffness table.** k_t is evaluated once per call on ``k_grid`` angles of one revolution (uniform
   within each smooth segment, both one-sided values at every jump angle; cached for value-hashable
   stiffness objects) and integrated twice (piecewise linear k_t), which gives each step's mean
   ``k̄`` and first moment ``m = ∫ (t − t_c) k_t dt`` in O(1).
3. **Step matrices.** Since A is affine in k, a step with the linear stiffness ``k̄ + s (t − t_c)``
   has, exactly to first order in s, the augmented transition matrix ``Φ = E(k̄) + m·D(k̄)`` with
   ``E = expm([[A(k̄), b], [0, 0]]·dt)`` and ``D`` from the Van Loan block exponential
   (:meth:`_System.expm_with_slope`); this is what keeps 100 kHz steps accurate to ~1e-6 on the
   curved real stiffness where step means alone (``step_model="mean"``) leave ~2e-4, and a Magnus
   commutator correction fails because ‖A‖dt ≈ 10³ (stiff coupling modes). E and D are
   interpolated in the scalar k̄: ``n_nodes`` (8) Chebyshev nodes over the range of the step means
   (checked against direct exponentials on every call, more nodes if needed: 8 reach the 1e-12
   round-off floor for the defaults), one batched Van Loan exponential at the nodes, a Chebyshev
   fit, one (S × 16) @ (16 × 121) product for all steps. ``dA/dk`` is built directly, never as
   A(1) − A(0), and the last row of every augmented matrix is set to exactly ``[0 … 0 1]``.
4. **Jumps.** A step containing a stiffness jump is split exactly there (the jump placed on a
   dt/2^12 grid, ≤ 1.2 ns off at 10 µs): each piece is written as a sum of binary lengths
   dt/2^j and every sub-step gets its own ``E + m·D`` from Chebyshev tables of those lengths — the
   intermediate stages of the same scaling-and-squaring chain, so they cost nothing extra.
5. **Steady state by a periodic (monodromy) start**, no warm-up: the one-revolution map
   ``x ↦ Φ x + c`` is the product of the step matrices, formed by a work-efficient two-sweep scan
   (pairwise products up a binary tree, ``log2 S`` batched matrix products; states back down the
   tree, ``log2 S`` batched matrix–vector products). ``x0 = (I − Φ)⁻¹ c`` starts the record on the
   periodic orbit (spectral radius of Φ ≈ 7e-19 per revolution for the defaults; a system without
   a unique attracting periodic orbit, spectral radius ≥ 1 − 1e-6, is rejected).
6. **Revolutions.** With S an integer, k_t and hence the step matrices repeat every revolution, so
   the steady-state record is its first revolution repeated ``n_rev`` times (``tile=True``,
   default). ``tile=False`` chains the recurrence through all revolutions instead (the tests use it
   to check that revolution 1 and n agree).

All small-matrix BLAS work runs under ``threadpoolctl`` with one thread (docs/model.md §5.5).
Milliseconds per record; the measured figures are in ``docs/notes.md`` (``benchmarks/bench_dynamics.py``).

``simulate(..., method="reference")`` — :func:`scipy.integrate.solve_ivp` (``"BDF"`` or ``"Radau"``)
on the same deviation equations from the same periodic initial state (the fast solver's, unless
``x0`` is given), integrated piecewise between consecutive stiffness jumps (and revolution starts),
so that no step straddles a jump: inside a piece the time is clamped to the piece, so k_t is always
taken on the piece's own side. k_t at the exact nominal angle of every right-hand-side call, from
one cubic spline per smooth segment through ``ref_k_grid`` (65536) points per revolution (a real
stiffness costs ~1 ms per scalar call), or from ``kt`` itself (``ref_k_grid=None``).
``rtol = 1e-10``, absolute tolerances ``rtol`` × the state's static magnitude (velocities: × 2π f_mesh),
the analytic Jacobian ``A(k_t(t))``, ``max_step`` one sample. Seconds per revolution (``docs/notes.md``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Protocol

import numpy as np
import param
from numpy.typing import NDArray

from .errors import InputError, check_int, check_range
from .params import Integer, Number, Schema, check_param

__all__ = [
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


# ---------------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------------
_POS = (False, True)   # (lower open, upper closed)
MAX_RECORD_SAMPLES = 2_000_000
"""Largest record [samples] a simulation accepts (its ten states take 160 MB; the signals and features of a
scenario several times that)."""


class DynamicsConfig(Schema):
    """Parameters of the dynamic model (docs/model.md §1.2 and §5, paper Table 1 and Section 3.2). Defaults: the paper's.

    The radii are not here: they come from the gear pair (:mod:`gearviz.geometry`); build the hashable
    solver input with :meth:`snapshot` (from a :class:`~gearviz.geometry.PairGeometry`) or
    :meth:`DynamicsParams.from_config`.
    """

    # Lower bounds: physical minima, not zero: a mass of 1e-320 kg is positive but overflows the model's matrices
    m1 = Number(0.700, bounds=(1e-3, 1e3), unit="kg", doc="Pinion mass m1 [kg]")
    m2 = Number(1.822, bounds=(1e-3, 1e3), unit="kg", doc="Gear mass m2 [kg]")
    k1 = Number(5.0e8, bounds=(1e3, 1e12), unit="N/m", doc="Pinion bearing stiffness k1 (y) [N/m]")
    k2 = Number(5.0e8, bounds=(1e3, 1e12), unit="N/m", doc="Gear bearing stiffness k2 (y) [N/m]")
    c1 = Number(4.0e5, bounds=(0.0, 1e8), unit="N·s/m", doc="Pinion bearing damping c1 (y) [N·s/m]")
    c2 = Number(4.0e5, bounds=(0.0, 1e8), unit="N·s/m", doc="Gear bearing damping c2 (y) [N·s/m]")
    kp = Number(4.0e7, bounds=(1.0, 1e10), unit="N·m/rad", doc="Motor–pinion coupling torsional stiffness kp [N·m/rad]")
    kg = Number(4.0e7, bounds=(1.0, 1e10), unit="N·m/rad", doc="Gear–load coupling torsional stiffness kg [N·m/rad]")
    cp = Number(3.0e4, bounds=(0.0, 1e7), unit="N·m·s/rad",
                 doc="Motor–pinion coupling torsional damping cp [N·m·s/rad]")
    cg = Number(3.0e4, bounds=(0.0, 1e7), unit="N·m·s/rad",
                 doc="Gear–load coupling torsional damping cg [N·m·s/rad]")
    M1 = Number(11.9, bounds=(0.01, 1e4), unit="N·m",
                 doc="Motor torque M1, constant [N·m]; the model keeps the teeth in contact, so it needs a load")
    f_load = Number(18.4, bounds=(0.01, 1e3), unit="Hz",
                     doc="Load (gear) shaft speed, imposed [Hz]; the pinion turns at f_load·Z2/Z1")
    zeta = Number(0.07, bounds=(0.0, 1.0), unit="",
                   doc="Mesh damping ratio ζ [-]: c_t = 2ζ√(m_e/k̄)·k_t (docs/model.md §5.2, resolved Eq. 21)")
    I1 = Number(None, allow_None=True, bounds=(1e-9, 10.0), unit="kg·m²",
                 doc="Pinion inertia [kg·m²]; None: solid disc at the pitch radius, m1·R1²/2")
    I2 = Number(None, allow_None=True, bounds=(1e-9, 10.0), unit="kg·m²",
                 doc="Gear inertia [kg·m²]; None: solid disc at the pitch radius, m2·R2²/2")
    Im = Number(1.0e-3, bounds=(1e-9, 10.0), unit="kg·m²",
                 doc="Motor inertia Im [kg·m²] (not in the paper; the vibration size depends strongly on it)")
    fs = Number(100e3, bounds=(0.0, 1e7), inclusive_bounds=_POS, unit="Hz",
                 doc="Sampling rate [Hz]; the record uses the nearest rate with a whole number of samples "
                     "per pinion revolution")
    n_rev = Integer(4, bounds=(1, 1000), doc="Record length in whole pinion revolutions [-]")
    max_harmonic = Integer(5, bounds=(1, 1000),
                            doc="Highest mesh harmonic analysed; fs must exceed 2·max_harmonic·f_mesh [-]")
    theta0 = Number(0.0, bounds=(-1e3, 1e3), unit="rad",
                     doc="Pinion angle at t = 0 (stiffness phase) [rad]; k_t is taken at θ0 + Ω1 t")
    method = param.Selector(default="fast", objects=["fast", "reference"],
                            doc="Solver: exact discretisation ('fast') or solve_ivp ('reference')")
    solver = param.Selector(default="BDF", objects=["BDF", "Radau"],
                            doc="solve_ivp method of the reference solver")

    def snapshot(self, geometry: Any) -> DynamicsParams:
        """Hashable solver input from this config and a :class:`~gearviz.geometry.PairGeometry`."""
        g1, g2 = geometry.pinion, geometry.gear
        return DynamicsParams.from_config(self, Rb1=g1.Rb, Rb2=g2.Rb, R1=g1.R, R2=g2.R, Z1=g1.Z, Z2=g2.Z)


class _PairInputs(Schema):
    """What a :class:`DynamicsParams` snapshot takes from the gear pair (defaults: the paper's pair, Table 1)."""

    Rb1 = Number(0.0304 * math.cos(math.radians(20.0)), bounds=(1e-4, 10.0), unit="m", doc="Pinion base radius [m]")
    Rb2 = Number(0.0496 * math.cos(math.radians(20.0)), bounds=(1e-4, 10.0), unit="m", doc="Gear base radius [m]")
    Z1 = Integer(19, bounds=(8, 400), doc="Pinion number of teeth [-]")
    Z2 = Integer(31, bounds=(8, 400), doc="Gear number of teeth [-]")


#: The snapshot's inertias for the paper's pair: solid discs at the pitch radii 30.4 and 49.6 mm (I = m R²/2).
_RESOLVED_DEFAULTS: dict[str, float] = {"I1": 0.700 * 0.0304**2 / 2, "I2": 1.822 * 0.0496**2 / 2}


def _schema_fields(owner: type[param.Parameterized]) -> tuple[str, ...]:
    return tuple(n for n in owner.param if n != "name")


#: The snapshot's fields: every :class:`DynamicsConfig` parameter, then the pair's radii and tooth counts.
_CONFIG_FIELDS: tuple[str, ...] = _schema_fields(DynamicsConfig)
_PAIR_FIELDS: tuple[str, ...] = _schema_fields(_PairInputs)
_OWNER: dict[str, type[param.Parameterized]] = {**dict.fromkeys(_CONFIG_FIELDS, DynamicsConfig),
                                                **dict.fromkeys(_PAIR_FIELDS, _PairInputs)}


def _annotation(p: param.Parameter) -> type:
    return int if isinstance(p, param.Integer) else str if isinstance(p, param.Selector) else float


class _DynamicsParamsBase:
    """Behaviour of :class:`DynamicsParams`; its dataclass fields are generated from the schema (below)."""

    # for readers and type checkers only; the fields themselves come from DynamicsConfig and _PairInputs
    m1: float
    m2: float
    k1: float
    k2: float
    c1: float
    c2: float
    kp: float
    kg: float
    cp: float
    cg: float
    M1: float
    f_load: float
    zeta: float
    I1: float
    I2: float
    Im: float
    fs: float
    n_rev: int
    max_harmonic: int
    theta0: float
    method: str
    solver: str
    Rb1: float
    Rb2: float
    Z1: int
    Z2: int

    def __post_init__(self) -> None:
        for name, owner in _OWNER.items():
            v = getattr(self, name)
            if name in ("I1", "I2") and v is None:
                raise InputError(name, "must be a number here (resolve None with DynamicsConfig.snapshot)")
            object.__setattr__(self, name, check_param(owner, name, v))
        # meshing gears share one base pitch: Rb1/Z1 = Rb2/Z2, i.e. Rb1·Ω1 = Rb2·Ω2 (module docstring)
        mismatch = self.Rb2 * self.Z1 / (self.Rb1 * self.Z2) - 1.0
        if abs(mismatch) > 1e-3:
            raise InputError("Rb2", f"base radii {self.Rb1:.6g} m, {self.Rb2:.6g} m do not match the tooth counts "
                                    f"{self.Z1}/{self.Z2} (base pitches differ by {mismatch:.2%}); expected "
                                    f"Rb2 = Rb1·Z2/Z1 = {self.Rb1 * self.Z2 / self.Z1:.6g} m")
        fmin = 2.0 * self.max_harmonic * self.f_mesh
        if not self.fs > fmin:
            raise InputError("fs", f"{self.fs:g} Hz must exceed 2·max_harmonic·f_mesh = 2·{self.max_harmonic}·"
                                   f"{self.f_mesh:.4g} Hz = {fmin:.6g} Hz")
        samples = self.n_rev * (self.fs / self.f_shaft)
        if not samples <= MAX_RECORD_SAMPLES:
            raise InputError("f_load", f"the record would hold {samples:.3g} samples (n_rev · fs / pinion speed "
                                       f"{self.f_shaft:.4g} Hz), more than {MAX_RECORD_SAMPLES:.0e}: raise f_load "
                                       "or lower fs or n_rev")

    # ---- construction --------------------------------------------------------------------------
    @classmethod
    def from_config(cls, config: DynamicsConfig, *, Rb1: float, Rb2: float, R1: float, R2: float,
                    Z1: int, Z2: int) -> DynamicsParams:
        """Snapshot ``config`` for a pair with base radii Rb1, Rb2, pitch radii R1, R2 [m], Z1, Z2 teeth.

        ``I1``/``I2`` left at None become solid discs at the pitch radius, ``I = m R²/2`` (docs/model.md §5.3).
        """
        R1 = check_range("R1", R1, 0.0, 10.0, lo_open=True, unit=" m")
        R2 = check_range("R2", R2, 0.0, 10.0, lo_open=True, unit=" m")
        kw: dict[str, Any] = {name: getattr(config, name) for name in _CONFIG_FIELDS}
        if kw["I1"] is None:
            kw["I1"] = check_param(DynamicsConfig, "m1", kw["m1"]) * R1**2 / 2.0
        if kw["I2"] is None:
            kw["I2"] = check_param(DynamicsConfig, "m2", kw["m2"]) * R2**2 / 2.0
        return cls(**kw, Rb1=Rb1, Rb2=Rb2, Z1=Z1, Z2=Z2)

    def replace(self, **changes: Any) -> DynamicsParams:
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - set(_OWNER)
        if unknown:
            raise InputError(sorted(unknown)[0], f"not a dynamics parameter; known: {sorted(_OWNER)}")
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    # ---- derived quantities --------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Samples in the record, ``n_rev · S`` (:func:`record_grid`)."""
        return self.n_rev * record_grid(self)[0]

    @property
    def f_shaft(self) -> float:
        """Pinion speed f1 = f_load·Z2/Z1 [Hz] (shaft frequency f_s of the paper)."""
        return self.f_load * self.Z2 / self.Z1

    @property
    def f_mesh(self) -> float:
        """Mesh frequency f_m = Z1·f1 = Z2·f_load [Hz]."""
        return self.f_load * self.Z2

    @property
    def omega1(self) -> float:
        """Nominal pinion (and motor) speed Ω1 [rad/s]."""
        return _TWO_PI * self.f_shaft

    @property
    def omega2(self) -> float:
        """Nominal gear speed Ω2 = load speed [rad/s]."""
        return _TWO_PI * self.f_load

    @property
    def m_e(self) -> float:
        """Equivalent mass m1m2/(m1 + m2) [kg] of the resolved mesh damping (Eq. 21)."""
        return self.m1 * self.m2 / (self.m1 + self.m2)

    def mesh_damping_factor(self, kbar: float) -> float:
        """β = 2ζ√(m_e/k̄) [s], so that c_t = β·k_t (docs/model.md §5.2, resolved Eq. 21)."""
        return 2.0 * self.zeta * math.sqrt(self.m_e / kbar)

    @property
    def static_y1(self) -> float:
        """Mean pinion displacement of the steady state, −M1/(Rb1·k1) [m] (module docstring)."""
        return -self.M1 / (self.Rb1 * self.k1)


_PARAMS_DOC = """Frozen, hashable input of :func:`simulate` (docs/model.md §5); a pipeline can cache on it.

    Generated from the schema: one field per :class:`DynamicsConfig` parameter (same names, units, bounds and
    defaults), with the inertias resolved to numbers, then the pair's base radii ``Rb1, Rb2`` [m] and tooth
    counts ``Z1, Z2``. Validated on construction (:class:`InputError` naming the field and its allowed range).
    The radii must share one base pitch, ``Rb1/Z1 = Rb2/Z2``, to 0.1 % (rounded radii pass; derive them from
    the geometry): the deviation equations impose ``Rb1 Ω1 = Rb2 Ω2`` exactly and use the radii only as
    lever arms.
    """

DynamicsParams = dataclasses.make_dataclass(
    "DynamicsParams",
    [(n, _annotation(o.param[n]), dataclasses.field(default=_RESOLVED_DEFAULTS.get(n, o.param[n].default)))
     for n, o in _OWNER.items()],
    bases=(_DynamicsParamsBase,), frozen=True, namespace={"__module__": __name__, "__doc__": _PARAMS_DOC})


# ---------------------------------------------------------------------------------------------------
# State-space form
# ---------------------------------------------------------------------------------------------------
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


def record_grid(params: DynamicsParams) -> tuple[int, float]:
    """Samples per revolution S and the record's sampling rate fs_eff = S·f1 [Hz] (module docstring)."""
    S = max(1, int(round(params.fs / params.f_shaft)))
    return S, S * params.f_shaft


# ---------------------------------------------------------------------------------------------------
# Result
# ---------------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------------
# Numerical kernels
# ---------------------------------------------------------------------------------------------------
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
    (e.g. FSB skewness), reordering the tail of the ranking; the cost is nil either way (docs/notes.md).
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


class _StiffnessTable:
    """k_t on one revolution with its first two antiderivatives (module docstring, step 2).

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


_CONTROLLER: Any = None


def _single_thread() -> Any:
    """Context manager pinning BLAS to one thread (threadpoolctl, controller cached)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")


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
    """The S augmented step matrices of one revolution (module docstring, steps 2–3)."""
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


# ---------------------------------------------------------------------------------------------------
# Solvers
# ---------------------------------------------------------------------------------------------------
def _check_kt(kt: Any) -> None:
    if not callable(kt):
        raise InputError("kt", "mesh stiffness must be callable, kt(theta) -> k_t [N/m]")
    if not hasattr(kt, "jump_angles"):
        raise InputError("kt", "mesh stiffness must provide jump_angles (angles of its discontinuities)")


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
