"""The plain Python API: :func:`simulate` one gear pair with one pit layout, end to end.

    >>> import gearviz
    >>> sim = gearviz.simulate(layout="severe", zeta=0.07)
    >>> sim.y1.mean()          # ≈ −M1/(Rb1·k1), the static deflection [m]
    >>> sim.fsb                # FSB signal on the record's angle grid [m]

It composes the layers (geometry → pitting → stiffness → dynamics → signals) without caching; the
dashboard and ``gearviz reproduce`` go through :class:`gearviz.pipeline.Pipeline` instead.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .dynamics import DynamicsConfig, DynamicsParams, DynamicsResult
from .dynamics import simulate as simulate_dynamics
from .errors import InputError, check_int
from .geometry import GearPair, PairGeometry
from .pitting import LEVELS, PitLayout, preset_layout, validate_layout
from .signals import SignalSet, make_signals
from .stiffness import MeshStiffness, mean_healthy_stiffness, mesh_stiffness

__all__ = ["Simulation", "simulate"]


@dataclass(frozen=True, eq=False)
class Simulation:
    """One simulated record and its decomposition (SI units throughout).

    Attributes
    ----------
    geometry, layout, stiffness, params
        The inputs as used: :class:`PairGeometry`, :class:`PitLayout`, :class:`MeshStiffness`,
        :class:`DynamicsParams`.
    record
        The :class:`DynamicsResult` (t [s], theta [rad], y1 [m], all ten states).
    signals
        The :class:`SignalSet` (RAW, RES, DIFF, FSB [m] on the angle grid, one point per time sample).
    """

    geometry: PairGeometry
    layout: PitLayout
    stiffness: MeshStiffness
    params: DynamicsParams
    record: DynamicsResult
    signals: SignalSet
    snr_db: float | None
    seed: int

    t = property(lambda self: self.record.t, doc="sample times [s]")
    angle = property(lambda self: self.record.theta, doc="pinion angle at each sample [rad]")
    y1 = property(lambda self: self.record.y1, doc="pinion displacement y1 [m] (noise free)")
    raw = property(lambda self: self.signals.raw, doc="RAW [m]")
    res = property(lambda self: self.signals.res, doc="RES [m]")
    diff = property(lambda self: self.signals.diff, doc="DIFF [m]")
    fsb = property(lambda self: self.signals.fsb, doc="FSB [m]")

    def params_dict(self) -> dict[str, Any]:
        """Everything needed to reproduce the record, JSON-serialisable."""
        g = self.geometry
        return {
            "pair": {"Z1": g.pinion.Z, "Z2": g.gear.Z, "module_mm": g.pinion.m * 1e3,
                     "pressure_angle_deg": float(np.degrees(g.pinion.alpha0)), "face_width_mm": g.L * 1e3,
                     "youngs_modulus_gpa": g.E / 1e9, "poisson": g.nu},
            "layout": self.layout.to_dict(),
            "dynamics": {k: v for k, v in self.params.__dict__.items()},
            "snr_db": self.snr_db, "seed": self.seed,
            "record": {"fs_hz": self.record.fs, "samples_per_rev": self.record.samples_per_rev,
                       "n_rev": self.record.n_rev, "f_shaft_hz": self.record.f_shaft, "f_mesh_hz": self.record.f_mesh,
                       "y1_static_m": self.record.y1_static, "method": self.record.method,
                       "solver": self.record.solver},
            "units": {"t": "s", "angle": "rad", "y1": "m", "raw": "m", "res": "m", "diff": "m", "fsb": "m"},
        }

    def to_npz(self, path: str | Path) -> Path:
        """Write ``t, angle, y1, raw, res, diff, fsb`` and ``params`` (a JSON string) to ``path``."""
        path = Path(path)
        np.savez(path, t=self.t, angle=self.angle, y1=self.y1, raw=self.raw, res=self.res, diff=self.diff,
                 fsb=self.fsb, params=np.array(json.dumps(self.params_dict())))
        return path


def _layout(layout: PitLayout | str | None, geo: PairGeometry, tooth: int) -> PitLayout:
    if layout is None:
        return PitLayout.healthy(geo.pinion.Z)
    if isinstance(layout, str):
        if layout not in LEVELS:
            raise InputError("level", f"{layout!r} is not one of {', '.join(LEVELS)}")
        return preset_layout(layout, geo, n=check_int("tooth", tooth, 0, geo.pinion.Z - 1))
    return validate_layout(layout, geo)


def simulate(pair: GearPair | PairGeometry | None = None, layout: PitLayout | str | None = "perfect",
             dynamics: DynamicsConfig | DynamicsParams | Mapping[str, Any] | None = None, method: str = "fast",
             *, zeta: float | None = None, snr_db: float | None = None, seed: int = 0, tooth: int = 3,
             n_harmonics: int | None = None, sideband_orders: int = 1) -> Simulation:
    """Simulate the pinion vibration of a (pitted) gear pair and decompose it (docs/model.md §2–§6).

    Parameters
    ----------
    pair
        The gear pair (Table 1 defaults when ``None``).
    layout
        A :class:`PitLayout`, a preset level name (``"perfect"``, ``"slight"``, ``"moderate"``,
        ``"severe"``; most damaged tooth ``tooth``), or ``None`` for healthy.
    dynamics
        A :class:`DynamicsConfig`, a :class:`DynamicsParams`, or a mapping of DynamicsConfig fields.
    method
        ``"fast"`` (exact discretisation) or ``"reference"`` (``solve_ivp``).
    zeta
        Mesh damping ratio, overriding the one in ``dynamics``.
    snr_db, seed
        White Gaussian noise added before the decomposition (``None``: none), docs/model.md §6.
    n_harmonics, sideband_orders
        Decomposition options of :func:`gearviz.signals.decompose`.
    """
    geo = pair if isinstance(pair, PairGeometry) else (pair or GearPair()).geometry()
    lay = _layout(layout, geo, tooth)
    if isinstance(dynamics, DynamicsParams):
        params = dynamics if zeta is None else dynamics.replace(zeta=zeta)
    else:
        cfg = dynamics if isinstance(dynamics, DynamicsConfig) else DynamicsConfig(**dict(dynamics or {}))
        if zeta is not None:
            cfg = DynamicsConfig(**{**cfg.param.values(), "zeta": zeta, "name": None})
        params = cfg.snapshot(geo)
    kt = mesh_stiffness(geo, lay)
    rec = simulate_dynamics(kt, mean_healthy_stiffness(geo), params, method=method)
    sig = make_signals(rec.t, rec.theta, rec.y1, n_rev=rec.n_rev, Z1=geo.pinion.Z, snr_db=snr_db, seed=seed,
                       n_harmonics=n_harmonics, sideband_orders=sideband_orders, points_per_rev=rec.samples_per_rev)
    return Simulation(geometry=geo, layout=lay, stiffness=kt, params=params, record=rec, signals=sig,
                      snr_db=sig.snr_db, seed=seed)
