"""Parameters of the dynamic model: the schema :class:`DynamicsConfig` and the frozen snapshot :class:`DynamicsParams`
the solvers take (docs/model.md §1.2 and §5, docs/dynamics.md §2 and §4.1).

The param class is the one description of each parameter (bounds, units, docs, defaults: the paper's Table 1 and
Section 3.2); the dataclass's fields are generated from it, so the two cannot drift.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import param

from ..errors import InputError, check_range
from ..geometry import GearPair
from ..params import COMMON, HIDDEN, Integer, Number, Schema, check_param, schema_fields

__all__ = ["MAX_RECORD_SAMPLES", "DynamicsConfig", "DynamicsParams", "record_grid"]

_TWO_PI = 2.0 * math.pi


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
    m1 = Number(0.700, bounds=(1e-3, 1e3), unit="kg", label="Pinion mass m1 [kg]", doc="Pinion mass m1 [kg]")
    m2 = Number(1.822, bounds=(1e-3, 1e3), unit="kg", label="Gear mass m2 [kg]", doc="Gear mass m2 [kg]")
    I1 = Number(None, allow_None=True, bounds=(1e-9, 10.0), unit="kg·m²", label="Pinion inertia I1 [kg·m²]",
                doc="Pinion inertia [kg·m²]; empty: a solid disc at the pitch radius, m1·R1²/2")
    I2 = Number(None, allow_None=True, bounds=(1e-9, 10.0), unit="kg·m²", label="Gear inertia I2 [kg·m²]",
                doc="Gear inertia [kg·m²]; empty: a solid disc at the pitch radius, m2·R2²/2")
    Im = Number(1.0e-3, bounds=(1e-9, 10.0), unit="kg·m²", label="Motor inertia Im [kg·m²]",
                doc="Motor inertia Im [kg·m²] (not in the paper; the vibration size depends strongly on it)")
    k1 = Number(5.0e8, bounds=(1e3, 1e12), unit="N/m", label="Pinion bearing stiffness k1 [N/m]",
                doc="Pinion bearing stiffness k1 (y) [N/m]")
    k2 = Number(5.0e8, bounds=(1e3, 1e12), unit="N/m", label="Gear bearing stiffness k2 [N/m]",
                doc="Gear bearing stiffness k2 (y) [N/m]")
    c1 = Number(4.0e5, bounds=(0.0, 1e8), unit="N·s/m", label="Pinion bearing damping c1 [N·s/m]",
                doc="Pinion bearing damping c1 (y) [N·s/m]")
    c2 = Number(4.0e5, bounds=(0.0, 1e8), unit="N·s/m", label="Gear bearing damping c2 [N·s/m]",
                doc="Gear bearing damping c2 (y) [N·s/m]")
    kp = Number(4.0e7, bounds=(1.0, 1e10), unit="N·m/rad", label="Motor–pinion coupling stiffness kp [N·m/rad]",
                doc="Motor–pinion coupling torsional stiffness kp [N·m/rad]")
    kg = Number(4.0e7, bounds=(1.0, 1e10), unit="N·m/rad", label="Gear–load coupling stiffness kg [N·m/rad]",
                doc="Gear–load coupling torsional stiffness kg [N·m/rad]")
    cp = Number(3.0e4, bounds=(0.0, 1e7), unit="N·m·s/rad", label="Motor–pinion coupling damping cp [N·m·s/rad]",
                doc="Motor–pinion coupling torsional damping cp [N·m·s/rad]")
    cg = Number(3.0e4, bounds=(0.0, 1e7), unit="N·m·s/rad", label="Gear–load coupling damping cg [N·m·s/rad]",
                doc="Gear–load coupling torsional damping cg [N·m·s/rad]")
    M1 = Number(11.9, bounds=(0.01, 1e4), unit="N·m", label="Motor torque M1 [N·m]",
                doc="Motor torque M1, constant [N·m]; the model keeps the teeth in contact, so it needs a load")
    f_load = Number(18.4, bounds=(0.01, 1e3), unit="Hz", label="Load shaft speed f_load [Hz]",
                    doc="Load (gear) shaft speed, imposed [Hz]; the pinion turns at f_load·Z2/Z1")
    zeta = Number(0.07, bounds=(0.0, 1.0), unit="", label="mesh damping ratio ζ", precedence=COMMON,
                  doc="Mesh damping ratio ζ [-]: c_t = 2ζ√(m_e/k̄)·k_t (docs/model.md §5.2, resolved Eq. 21)")
    fs = Number(100e3, bounds=(0.0, 1e7), inclusive_bounds=_POS, unit="Hz", label="Sampling rate fs [Hz]",
                doc="Sampling rate [Hz]; the record uses the nearest rate with a whole number of samples "
                    "per pinion revolution")
    n_rev = Integer(4, bounds=(1, 1000), label="Record length n_rev [revolutions]",
                    doc="Record length in whole pinion revolutions [-]")
    max_harmonic = Integer(5, bounds=(1, 1000), label="Highest mesh harmonic analysed",
                           doc="Highest mesh harmonic analysed; fs must exceed 2·max_harmonic·f_mesh [-]")
    theta0 = Number(0.0, bounds=(-1e3, 1e3), unit="rad", label="Pinion angle at t = 0, θ0 [rad]",
                    doc="Pinion angle at t = 0 (stiffness phase) [rad]; k_t is taken at θ0 + Ω1 t")
    # not dashboard fields: the reference ODE solver takes 15–40 s a record
    method = param.Selector(default="fast", objects=["fast", "reference"], label="solver", precedence=HIDDEN,
                            doc="Solver: exact discretisation ('fast') or solve_ivp ('reference')")
    solver = param.Selector(default="BDF", objects=["BDF", "Radau"], label="reference solver's method",
                            precedence=HIDDEN, doc="solve_ivp method of the reference solver")

    def snapshot(self, geometry: Any) -> DynamicsParams:
        """Hashable solver input from this config and a :class:`~gearviz.geometry.PairGeometry`."""
        g1, g2 = geometry.pinion, geometry.gear
        return DynamicsParams.from_config(self, Rb1=g1.Rb, Rb2=g2.Rb, R1=g1.R, R2=g2.R, Z1=g1.Z, Z2=g2.Z)


class _PairInputs(Schema):
    """What a :class:`DynamicsParams` snapshot takes from the gear pair (defaults: the paper's pair, Table 1)."""

    Rb1 = Number(0.0304 * math.cos(math.radians(20.0)), bounds=(1e-4, 10.0), unit="m", doc="Pinion base radius [m]")
    Rb2 = Number(0.0496 * math.cos(math.radians(20.0)), bounds=(1e-4, 10.0), unit="m", doc="Gear base radius [m]")
    # the tooth counts as the gear pair's schema declares them (one set of bounds)
    Z1 = Integer(GearPair.param["Z1"].default, bounds=GearPair.param["Z1"].bounds, doc=GearPair.param["Z1"].doc)
    Z2 = Integer(GearPair.param["Z2"].default, bounds=GearPair.param["Z2"].bounds, doc=GearPair.param["Z2"].doc)


#: The snapshot's inertias for the paper's pair: solid discs at the pitch radii 30.4 and 49.6 mm (I = m R²/2).
_RESOLVED_DEFAULTS: dict[str, float] = {"I1": 0.700 * 0.0304**2 / 2, "I2": 1.822 * 0.0496**2 / 2}


#: The snapshot's fields: every :class:`DynamicsConfig` parameter, then the pair's radii and tooth counts.
_CONFIG_FIELDS: tuple[str, ...] = schema_fields(DynamicsConfig)
_PAIR_FIELDS: tuple[str, ...] = schema_fields(_PairInputs)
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
        # meshing gears share one base pitch: Rb1/Z1 = Rb2/Z2, i.e. Rb1·Ω1 = Rb2·Ω2 (docs/dynamics.md §2)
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
        """Mean pinion displacement of the steady state, −M1/(Rb1·k1) [m] (docs/dynamics.md §3)."""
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

def record_grid(params: DynamicsParams) -> tuple[int, float]:
    """Samples per revolution S and the record's sampling rate fs_eff = S·f1 [Hz] (docs/dynamics.md §4.1, step 1)."""
    S = max(1, int(round(params.fs / params.f_shaft)))
    return S, S * params.f_shaft
