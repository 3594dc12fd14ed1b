"""The plain Python API: :func:`simulate` one gear pair with one pit layout, end to end.

    >>> import gearviz
    >>> sim = gearviz.simulate(layout="severe", zeta=0.07)
    >>> sim.y1.mean()          # ≈ −M1/(Rb1·k1), the static deflection [m]
    >>> sim.fsb                # FSB signal on the record's angle grid [m]

It is a thin face over :class:`gearviz.pipeline.Pipeline` (the chain of the dashboard and ``gearviz
reproduce``): the stiffness, the record and the signals are the pipeline's stages for one condition, so one
condition gives the same numbers here as in a scenario (and in ``features.csv`` of ``gearviz reproduce``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .dynamics import DynamicsConfig, DynamicsParams, DynamicsResult
from .errors import InputError, check_int
from .geometry import GearPair, PairGeometry
from .pipeline import Pipeline, shared_pipeline
from .pitting import LEVELS, PitLayout, preset_layout, validate_layout
from .signals import SIGNAL_KEYS, SignalSet, check_seed, check_signal_options, check_snr, order_resample
from .stiffness import MeshStiffness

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
        The :class:`SignalSet` (RAW, RES, DIFF, FSB [m] on the order-domain angle grid :attr:`order_angle`,
        ``n_rev`` revolutions of a 5-smooth number of points each, docs/model.md §6).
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
    order_angle = property(lambda self: self.signals.angle, doc="pinion angle of each RAW/RES/DIFF/FSB point [rad]")
    order_time = property(lambda self: self.signals.time,
                          doc="equivalent time of each RAW/RES/DIFF/FSB point at the mean shaft speed [s]")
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
                       "points_per_rev": self.signals.points_per_rev,
                       "fs_order_hz": self.signals.fs, "n_rev": self.record.n_rev,
                       "f_shaft_hz": self.record.f_shaft, "f_mesh_hz": self.record.f_mesh,
                       "y1_static_m": self.record.y1_static, "method": self.record.method,
                       "solver": self.record.solver},
            "units": {"t": "s", "angle": "rad", "y1": "m", **dict.fromkeys(SIGNAL_KEYS, "m")},
            "grid": "order domain: n_rev · points_per_rev pinion angles (t at the mean shaft speed, fs_order_hz); "
                    "y1 interpolated onto it (noise free), raw/res/diff/fsb as analysed (docs/model.md §6)",
        }

    def order_y1(self) -> np.ndarray:
        """y1 [m] (noise free, static deflection included) interpolated onto :attr:`order_angle` as the signals are
        (:func:`gearviz.signals.order_resample`); without noise ``order_y1() − its mean`` is RAW to round-off."""
        return order_resample(self.angle, self.y1, self.record.n_rev, self.signals.points_per_rev)[1]

    def to_npz(self, path: str | Path) -> Path:
        """Write the analysed record on its order-domain grid to ``path``: ``t`` (:attr:`order_time`), ``angle``
        (:attr:`order_angle`), ``y1`` (:meth:`order_y1`), ``raw, res, diff, fsb`` and ``params`` (a JSON string).

        These are the arrays the features are computed from: :func:`gearviz.features.feature_matrix` of the files
        of a scenario's conditions gives that scenario's features (``gearviz reproduce``'s ``features.csv``).
        The time-domain record is :attr:`t`, :attr:`angle`, :attr:`y1` (and :attr:`record`).
        """
        path = Path(path)
        np.savez(path, t=self.order_time, angle=self.order_angle, y1=self.order_y1(), raw=self.raw,
                 res=self.res, diff=self.diff, fsb=self.fsb, params=np.array(json.dumps(self.params_dict())))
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
             n_harmonics: int | None = None, sideband_orders: int = 1, pipeline: Pipeline | None = None) -> Simulation:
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
    pipeline
        The :class:`~gearviz.pipeline.Pipeline` whose stages (and caches) compute it; default the process's
        shared one (:func:`~gearviz.pipeline.shared_pipeline`).
    """
    n_harmonics, sideband_orders = check_signal_options(n_harmonics, sideband_orders)
    snr_db, seed = check_snr(snr_db), check_seed(seed)
    geo = pair if isinstance(pair, PairGeometry) else (pair or GearPair()).geometry()
    lay = _layout(layout, geo, tooth)
    if isinstance(dynamics, DynamicsParams):
        params = dynamics if zeta is None else dynamics.replace(zeta=zeta)
    else:
        cfg = dynamics if isinstance(dynamics, DynamicsConfig) else DynamicsConfig(**dict(dynamics or {}))
        if zeta is not None:
            cfg = DynamicsConfig(**{**cfg.param.values(), "zeta": zeta, "name": None})
        params = cfg.snapshot(geo)
    if method != params.method:
        params = params.replace(method=method)
    pipe = pipeline or shared_pipeline()
    sig = pipe.signals(geo, lay, params, snr_db, seed, n_harmonics, sideband_orders)
    return Simulation(geometry=geo, layout=lay, stiffness=pipe.pair_stiffness(geo, lay), params=params,
                      record=pipe.record(geo, lay, params), signals=sig, snr_db=sig.snr_db, seed=seed)
