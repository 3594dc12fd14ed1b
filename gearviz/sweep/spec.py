"""The definition of a sweep (:class:`SweepSpec`): base scenario, axes, seeds, the damaged condition and tooth;
its points, the records they need, their scenarios, the work budget and the JSON that re-runs it.

A **point** is one combination of axis values. Points that differ only in the noise fields
(:data:`~gearviz.sweep.axes.NOISE_FIELDS`) share one **record** (one simulated damaged condition): the record is
simulated once and every noise level and seed is added to it. The budget (:class:`SweepBudget`) is checked on
these counts before anything is simulated.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import param

from ..dynamics import DynamicsConfig
from ..errors import InputError, check_int, excerpt, parse_json
from ..geometry import GearPair, PairGeometry, derive
from ..pitting import PitLayout, carry_layout, pit_row, preset_layout
from ..scenario import DYNAMICS_FIELDS, MAX_SEEDS, NOISE_REFERENCES, PAIR_FIELDS, Condition, Scenario
from .axes import (
    NOISE_FIELDS,
    PIT_FIELDS,
    Axis,
    _tooth_row,
    axis_fields,
    check_axes,
    check_condition,
    default_tooth,
    grid_size,
    latin_hypercube,
)

__all__ = ["SweepSpec", "SweepBudget", "DEFAULT_BUDGET", "MAX_SWEEP_POINTS", "MAX_SWEEP_RECORDS",
           "MAX_SWEEP_SETS", "MAX_SWEEP_SAMPLES", "METHODS", "single_pit_scenario"]

#: Most points of one sweep.
MAX_SWEEP_POINTS = 20_000
#: Most simulated records (damaged conditions) of one sweep.
MAX_SWEEP_RECORDS = 2_000
#: Most noisy feature sets (points × seeds) of one sweep: 114 float64 each, 182 MB at the limit.
MAX_SWEEP_SETS = 200_000
#: Most samples analysed in all (noisy feature sets × samples per record).
MAX_SWEEP_SAMPLES = 3_000_000_000
METHODS = ("grid", "lhs")


@dataclass(frozen=True)
class SweepBudget:
    """Limits of one sweep, checked before any work (a course server may pass smaller ones, docs/deploy.md)."""

    points: int = MAX_SWEEP_POINTS
    records: int = MAX_SWEEP_RECORDS
    sets: int = MAX_SWEEP_SETS
    samples: int = MAX_SWEEP_SAMPLES


DEFAULT_BUDGET = SweepBudget()


def single_pit_scenario(tooth: int = 3, radius_mm: float = 1.0, depth_mm: float = 1.0, snr_db: float = 0.0
                        ) -> Scenario:
    """perfect → one pit (condition 1, on ``tooth`` at the pitch line) → the severe preset: the base of the CLI's
    detectability sweeps (the severe end keeps the scenario a propagation the first tab can rank)."""
    base = Scenario()
    geo = base.geometry()
    pit = PitLayout.healthy(geo.pinion.Z, "one pit").with_tooth(
        tooth, pit_row(1, geo.pinion.pitch_height * 1e3, geo.L * 1e3, radius_mm, depth_mm))
    conds = (Condition("perfect", preset_layout("perfect", geo)), Condition("one pit", pit),
             Condition("severe", preset_layout("severe", geo)))
    return base.replace(conditions=conds, snr_db=snr_db)


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep computes; :meth:`to_json` / :meth:`from_json` round-trip it, :meth:`run` runs it.

    Parameters
    ----------
    scenario
        The base scenario; condition 0 is the healthy reference.
    axes
        The swept fields (:class:`~gearviz.sweep.axes.Axis`).
    seeds
        Noise seeds per point (``scenario.seed …``), 2 … :data:`gearviz.scenario.MAX_SEEDS`.
    method
        ``"grid"``: every combination of the axes' values; ``"lhs"``: ``n_points`` Latin-hypercube points over
        the axes' ranges (``lhs_seed``).
    condition, tooth
        The damaged condition (default the last) and the tooth the pit fields act on (default its most pitted).
    """

    scenario: Scenario
    axes: tuple[Axis, ...]
    seeds: int = 20
    method: str = "grid"
    n_points: int | None = None
    lhs_seed: int = 0
    condition: int = -1
    tooth: int | None = None
    budget: SweepBudget = field(default=DEFAULT_BUDGET, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.scenario, Scenario):
            raise InputError("scenario", f"must be a Scenario, got {type(self.scenario).__name__}")
        set_(self, "seeds", check_int("seeds", self.seeds, 2, MAX_SEEDS))
        set_(self, "condition", check_condition(self.scenario, self.condition))
        z1 = self.scenario.geometry().pinion.Z
        set_(self, "tooth", default_tooth(self.scenario, self.condition) if self.tooth is None
             else check_int("tooth", self.tooth, 0, z1 - 1))
        if self.method not in METHODS:
            raise InputError("method", f"must be 'grid' or 'lhs', got {excerpt(self.method)}")
        set_(self, "axes", check_axes(tuple(self.axes) if isinstance(self.axes, list) else self.axes,
                                      self.fields()))
        if self.method == "lhs":
            set_(self, "n_points", check_int("--lhs", self.n_points, 1, self.budget.points))
        elif self.n_points is not None:
            raise InputError("--lhs", "a number of points is given for a Latin hypercube (method 'lhs') only")
        if self.scenario.snr_db is None and "snr_db" not in self.axis_names:
            raise InputError("snr_db", "a sweep compares noise seeds: give an snr_db axis or a scenario with noise")

    # --- the points ----------------------------------------------------------------------------------
    def fields(self) -> dict[str, tuple]:
        return axis_fields(self.scenario, self.condition, self.tooth)

    @property
    def axis_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    def n_grid(self) -> int:
        return grid_size(self.axes) if self.method == "grid" else int(self.n_points)

    def n_records(self) -> int:
        """Simulated records of the grid (the product of the non-noise axes' lengths); at most ``n_points`` for a
        Latin hypercube (points sharing all non-noise values share a record)."""
        if self.method == "lhs":
            return int(self.n_points)
        return grid_size([a for a in self.axes if a.name not in NOISE_FIELDS])

    def points(self) -> list[dict[str, float]]:
        """Every point ``{axis: value}``: the grid in axis order (the last axis fastest) or the hypercube's."""
        if self.method == "lhs":
            return latin_hypercube(self.axes, self.n_points, self.fields(), self.lhs_seed)
        names = self.axis_names
        return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(a.values for a in self.axes))]

    def record_groups(self, points: Sequence[Mapping[str, float]]) -> dict[tuple, list[int]]:
        """Point indices grouped by their non-noise values (one simulated record per group), in first-seen order."""
        model = [n for n in self.axis_names if n not in NOISE_FIELDS]
        groups: dict[tuple, list[int]] = {}
        for i, p in enumerate(points):
            groups.setdefault(tuple(p[n] for n in model), []).append(i)
        return groups

    def check_budget(self, points: int, records: int, samples_per_record: int | None = None) -> None:
        """Refuse a sweep over :attr:`budget`, naming what it would cost."""
        b = self.budget
        sets = points * self.seeds
        cost = (f"{points:,} points ({records:,} simulated records × their noise levels) × {self.seeds} seeds = "
                f"{sets:,} noisy feature sets")
        if points > b.points:
            raise InputError("axes", f"{cost}: more than the limit of {b.points:,} points; use fewer values")
        if records > b.records:
            raise InputError("axes", f"{cost}: more than the limit of {b.records:,} simulated records; use fewer "
                                     "values on the pit and model axes")
        if sets > b.sets:
            raise InputError("seeds", f"{cost}: more than the limit of {b.sets:,} noisy feature sets; use fewer "
                                      "seeds or values")
        if samples_per_record is not None and sets * samples_per_record > b.samples:
            raise InputError("seeds", f"{cost} of {samples_per_record:,} samples each = "
                                      f"{sets * samples_per_record:,} samples, more than the limit of "
                                      f"{b.samples:,}; use fewer seeds or values or a shorter record")

    # --- the scenario of a point -----------------------------------------------------------------------
    def point_scenario(self, point: Mapping[str, float]) -> Scenario:
        """The base scenario with ``point``'s values: a :class:`Scenario` that :class:`~gearviz.pipeline.Pipeline`
        runs to the same features (condition 0 healthy, :attr:`condition` damaged), seeds :attr:`seeds`."""
        try:
            return self._point_scenario(point)
        except InputError as e:
            shown = ", ".join(f"{k}={v:g}" for k, v in point.items())
            names = [k for k in point if k not in NOISE_FIELDS] or list(point)
            raise InputError(f"axis {names[0]}", f"the point {shown} is not a valid scenario: {e}") from None

    def _point_scenario(self, point: Mapping[str, float]) -> Scenario:
        sc = self.scenario
        pair = dict(sc.pair) | {k: _typed(k, v) for k, v in point.items() if k in PAIR_FIELDS}
        dyn = dict(sc.dynamics) | {k: _typed(k, v) for k, v in point.items() if k in DYNAMICS_FIELDS}
        kw: dict[str, Any] = {"pair": pair, "dynamics": dyn, "seeds": self.seeds}
        if "zeta" in point:
            kw["zeta"] = point["zeta"]
        if "snr_db" in point:
            kw["snr_db"] = point["snr_db"]
        if "noise_reference" in point:
            kw["noise_reference"] = NOISE_REFERENCES[int(point["noise_reference"])]
        conds = sc.conditions
        if pair != dict(sc.pair):
            old_geo, geo = sc.geometry(), _geometry(pair)
            conds = tuple(Condition(c.name, carry_layout(c.layout, old_geo, geo, self.tooth), c.label) for c in conds)
        if any(k in PIT_FIELDS for k in point):
            conds = self._pitted(conds, point, pair)
        kw["conditions"] = conds
        return sc.replace(**kw)

    def _pitted(self, conds: tuple[Condition, ...], point: Mapping[str, float], pair: dict) -> tuple[Condition, ...]:
        count, r, d, u = _tooth_row(self.scenario, self.condition, self.tooth)
        count = int(point.get("pit_count", count))
        r, d, u = point.get("radius_mm", r), point.get("depth_mm", d), point.get("u_mm", u)
        tooth = int(point.get("tooth", self.tooth))
        geo = _geometry(pair)
        if tooth >= geo.pinion.Z:
            raise InputError("tooth", f"tooth {tooth} is not on a pinion of Z1 = {geo.pinion.Z}")
        c = conds[self.condition]
        layout = c.layout.with_tooth(self.tooth, ()).with_tooth(tooth, pit_row(count, u, geo.L * 1e3, r, d))
        out = list(conds)
        out[self.condition] = Condition(c.name, layout, c.label)
        return tuple(out)

    # --- JSON ------------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"scenario": self.scenario.to_dict(), "axes": [a.to_dict() for a in self.axes], "seeds": self.seeds,
                "method": self.method, "n_points": self.n_points, "lhs_seed": self.lhs_seed,
                "condition": self.condition, "tooth": self.tooth}

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), **kw)

    @classmethod
    def from_dict(cls, d: Any, budget: SweepBudget = DEFAULT_BUDGET) -> SweepSpec:
        if not isinstance(d, Mapping) or "scenario" not in d or "axes" not in d:
            raise InputError("sweep", f"must be an object with 'scenario' and 'axes', got {excerpt(d)}")
        unknown = set(d) - {"scenario", "axes", "seeds", "method", "n_points", "lhs_seed", "condition", "tooth"}
        if unknown:
            raise InputError("sweep", f"unknown keys {excerpt(sorted(map(str, unknown)))}")
        axes = d["axes"]
        if not isinstance(axes, list):
            raise InputError("axes", f"must be a list of axes, got {excerpt(axes)}")
        kw = {k: d[k] for k in ("seeds", "method", "n_points", "lhs_seed", "condition", "tooth") if k in d}
        return cls(scenario=Scenario.from_dict(d["scenario"]),
                   axes=tuple(Axis.from_dict(a, f"axes[{i}]") for i, a in enumerate(axes)), budget=budget, **kw)

    @classmethod
    def from_json(cls, text: str, budget: SweepBudget = DEFAULT_BUDGET) -> SweepSpec:
        return cls.from_dict(parse_json(text, "sweep"), budget)


def _geometry(pair: Mapping[str, Any]) -> PairGeometry:
    """The geometry of a pair of checked overrides (memoised)."""
    return _derived(tuple(sorted(pair.items())))


@lru_cache(maxsize=256)
def _derived(pair: tuple[tuple[str, Any], ...]) -> PairGeometry:
    return derive(**dict(pair))


def _typed(name: str, v: float) -> float | int:
    """An axis value as its field's type (whole-number fields as int)."""
    owner = GearPair if name in PAIR_FIELDS else DynamicsConfig
    return int(round(v)) if isinstance(owner.param[name], param.Integer) else float(v)
