"""Sweep axes: which scenario field varies over which values (docs/explore.md).

An :class:`Axis` names one sweepable numeric field and the values it takes. :func:`axis_fields` lists every
sweepable field of a scenario with its allowed range, taken from the schema that checks it anyway: the
:class:`~gearviz.geometry.GearPair` and :class:`~gearviz.dynamics.DynamicsConfig` parameter bounds
(:func:`gearviz.params.check_param`), the SNR range of :mod:`gearviz.signals` and, for the pit fields, the flank
of the scenario's own pinion (:func:`gearviz.pitting.validate_layout`'s rules). :func:`parse_axis` reads the
command-line form; :func:`latin_hypercube` spreads ``n`` points over the axes' ranges
(``scipy.stats.qmc.LatinHypercube``, McKay, Beckman & Conover 1979).

Field groups:

* **pit fields** act on one tooth of the damaged condition (:data:`PIT_FIELDS`): the tooth's pits become one
  row of ``pit_count`` pits of radius ``radius_mm`` and depth ``depth_mm`` centred at height ``u_mm``;
  ``tooth`` moves that row to another tooth;
* **noise fields** (:data:`NOISE_FIELDS`) re-use the clean record: ``snr_db`` and ``noise_reference``
  (0 = each condition's own variance, 1 = the healthy record's, :data:`gearviz.scenario.NOISE_REFERENCES`);
* **model fields**: ``zeta``, every numeric :class:`GearPair` field (``module_mm``, ``Z2`` …) and every numeric
  :class:`DynamicsConfig` field (``f_load``, ``M1``, ``n_rev`` …).
"""

from __future__ import annotations

import inspect
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import param

from ..dynamics import DynamicsConfig
from ..errors import InputError, check_int, excerpt, parse_float, range_text
from ..geometry import GearPair, PairGeometry
from ..pitting import MAX_PITS_PER_TOOTH
from ..scenario import DYNAMICS_FIELDS, PAIR_FIELDS, Scenario
from ..signals import SNR_RANGE_DB

__all__ = ["Axis", "AxisField", "parse_axis", "axis_fields", "check_axes", "latin_hypercube", "grid_size",
           "PIT_FIELDS", "NOISE_FIELDS", "MAX_AXIS_VALUES", "MIN_PIT_MM"]

#: Fields acting on the chosen tooth of the damaged condition.
PIT_FIELDS: tuple[str, ...] = ("radius_mm", "depth_mm", "pit_count", "u_mm", "tooth")
#: Fields that only change the added noise (the clean records are re-used).
NOISE_FIELDS: tuple[str, ...] = ("snr_db", "noise_reference")
#: Most values one axis may hold.
MAX_AXIS_VALUES = 1000
#: Smallest pit radius and depth a sweep offers [mm] (the model accepts any positive size).
MIN_PIT_MM = 0.01

#: (label, unit, lo, hi, integer) of one sweepable field.
AxisField = tuple[str, str, float, float, bool]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,39}$")


@dataclass(frozen=True)
class Axis:
    """One swept field and its values (in the order given)."""

    name: str
    values: tuple[float, ...]
    label: str = ""
    unit: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", tuple(float(v) for v in self.values))

    @property
    def lo(self) -> float:
        return min(self.values)

    @property
    def hi(self) -> float:
        return max(self.values)

    def to_dict(self) -> dict:
        return {"name": self.name, "values": list(self.values), "label": self.label, "unit": self.unit}

    @classmethod
    def from_dict(cls, d: Any, where: str = "axis") -> Axis:
        if not isinstance(d, Mapping) or "name" not in d or "values" not in d:
            raise InputError(where, f"must be an object with 'name' and 'values', got {excerpt(d)}")
        vals = d["values"]
        if not isinstance(vals, list) or not vals:
            raise InputError(f"{where}.values", f"must be a non-empty list of numbers, got {excerpt(vals)}")
        return cls(name=str(d["name"]), values=tuple(_number(f"axis {d['name']}", v) for v in vals),
                   label=str(d.get("label", "")), unit=str(d.get("unit", "")))


def _number(field: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(field, f"values must be finite numbers, got {excerpt(v)}")
    return float(v)


# --------------------------------------------------------------------------------------------------
# the fields and their bounds
# --------------------------------------------------------------------------------------------------
def _doc_label(p: param.Parameter) -> str:
    return re.split(r"\s*[\[;]", p.doc or "")[0].strip()


def _param_field(owner: type[param.Parameterized], name: str) -> AxisField:
    p = owner.param[name]
    lo, hi = p.bounds or (-math.inf, math.inf)
    return (_doc_label(p), getattr(p, "unit", ""), float(lo), float(hi), isinstance(p, param.Integer))


def _tooth_row(sc: Scenario, condition: int, tooth: int) -> tuple[int, float, float, float]:
    """(count, radius, depth, u) of the first row of ``tooth`` (defaults for a pit-free tooth: one pit of 1 mm
    radius and depth at the pitch line)."""
    pits = sc.conditions[condition].layout.teeth[tooth]
    if not pits:
        return 1, 1.0, 1.0, sc.geometry().pinion.pitch_height * 1e3
    first = pits[0]
    count = sum(1 for p in pits if abs(p.u_mm - first.u_mm) < 1e-9)
    return count, first.radius_mm, first.depth_mm, first.u_mm


def _pit_fields(geo: PairGeometry, row: tuple[int, float, float, float]) -> dict[str, AxisField]:
    count, r, _, u = row
    base, tip = geo.pinion.base_height * 1e3, geo.pinion.tip_height * 1e3
    L = geo.L * 1e3
    r_max = min(tip - base, L) / 2
    top = min(u + r, tip) * 1e-3
    thick = 2e3 * float(np.asarray(geo.pinion.half_thickness_at(np.array([top])))[0])
    fit = max(1, min(MAX_PITS_PER_TOOTH, int(math.floor(L / (2 * r) + 1e-9))))
    return {
        "radius_mm": ("pit radius", "mm", MIN_PIT_MM, min(r_max, L / (2 * count), u - base, tip - u), False),
        "depth_mm": ("pit depth", "mm", MIN_PIT_MM, thick * (1 - 1e-6), False),
        "pit_count": ("pits in the row", "", 1.0, float(fit), True),
        "u_mm": ("pit height on the flank", "mm", base + r, tip - r, False),
        "tooth": ("pitted tooth (0-based)", "", 0.0, float(geo.pinion.Z - 1), True),
    }


def axis_fields(scenario: Scenario, condition: int = -1, tooth: int | None = None) -> dict[str, AxisField]:
    """Every sweepable field of ``scenario``: ``{name: (label, unit, lo, hi, integer)}``.

    The pit bounds are those of the flank of ``scenario``'s pinion for the first pit row of ``tooth``
    (default :func:`default_tooth`) of condition ``condition`` (default the last): the radius fits on the flank
    and across the face ``pit_count`` times, the depth stays below the section thickness at the pit's top edge,
    the height keeps the pit on the involute flank. A combination of values is checked point by point before a
    sweep starts.
    """
    ci = check_condition(scenario, condition)
    t = default_tooth(scenario, ci) if tooth is None else check_int("tooth", tooth, 0, scenario.geometry().pinion.Z - 1)
    out = _pit_fields(scenario.geometry(), _tooth_row(scenario, ci, t))
    out["zeta"] = _param_field(DynamicsConfig, "zeta")
    out["zeta"] = ("mesh damping ratio ζ",) + out["zeta"][1:]
    out["snr_db"] = ("signal-to-noise ratio", "dB", *SNR_RANGE_DB, False)
    out["noise_reference"] = ("noise reference (0 each condition, 1 healthy)", "", 0.0, 1.0, True)
    for name in PAIR_FIELDS:
        out[name] = _param_field(GearPair, name)
    for name in DYNAMICS_FIELDS:
        p = DynamicsConfig.param[name]
        if isinstance(p, param.Number):   # Integer is a Number; the solver selectors are not swept
            out[name] = _param_field(DynamicsConfig, name)
    return out


def check_condition(scenario: Scenario, condition: int) -> int:
    """Index of the damaged condition (negative counts from the end); not the healthy reference 0."""
    n = len(scenario.conditions)
    i = check_int("condition", condition, -n, n - 1)
    i = i % n
    if i == 0:
        raise InputError("condition", "the damaged condition must not be the healthy reference (condition 0); "
                                      f"choose one of 1 … {n - 1}")
    return i


def default_tooth(scenario: Scenario, condition: int) -> int:
    """The tooth of ``condition`` with the largest pitted area (the first such), or tooth 3 (0 on tiny pinions)."""
    teeth = scenario.conditions[condition].layout.teeth
    areas = [sum(p.area_mm2 for p in pits) for pits in teeth]
    if max(areas) > 0:
        return int(np.argmax(areas))
    return 3 if len(teeth) > 3 else 0


# --------------------------------------------------------------------------------------------------
# parsing and checking
# --------------------------------------------------------------------------------------------------
def parse_axis(text: str, scenario: Scenario | None = None, condition: int = -1, tooth: int | None = None) -> Axis:
    """An :class:`Axis` from ``"name=start:stop:n"`` (``n`` evenly spaced values, ends included),
    ``"name=v1,v2,…"`` (a list) or ``"name=v"``; checked against ``axis_fields(scenario, condition, tooth)``
    (without a scenario: the command line's default base, :func:`gearviz.sweep.spec.single_pit_scenario` with its
    single pit, condition 1, as the damaged condition)."""
    if not isinstance(text, str) or "=" not in text or len(text) > 20_000:
        raise InputError("--axis", f"must read name=start:stop:n or name=v1,v2,…, got {excerpt(text)}")
    name, _, spec = (s.strip() for s in text.partition("="))
    if not _NAME.match(name):
        raise InputError("--axis", f"{excerpt(name)} is not a field name")
    field = f"axis {name}"
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise InputError(field, f"a grid reads start:stop:n, got {excerpt(spec)}")
        start, stop = parse_float(field, parts[0]), parse_float(field, parts[1])
        try:
            n = int(parts[2])
        except ValueError:
            raise InputError(field, f"the number of values n must be a whole number, got {excerpt(parts[2])}") from None
        if not 1 <= n <= MAX_AXIS_VALUES:
            raise InputError(field, f"n = {n} values is outside the allowed range [1, {MAX_AXIS_VALUES}]")
        values = tuple(np.linspace(start, stop, n).tolist()) if n > 1 else (start,)
    else:
        items = [s for s in spec.split(",")]
        if not spec or any(not s.strip() for s in items):
            raise InputError(field, f"needs values, as v1,v2,… or start:stop:n, got {excerpt(spec)}")
        values = tuple(parse_float(field, s) for s in items)
    if scenario is None:
        from .spec import single_pit_scenario

        scenario, condition = single_pit_scenario(), 1
    fields = axis_fields(scenario, condition, tooth)
    return check_axes([Axis(name, values)], fields)[0]


def check_axes(axes: Sequence[Axis], fields: Mapping[str, AxisField]) -> tuple[Axis, ...]:
    """``axes`` checked against ``fields`` (names, ranges, whole numbers, no repeats), labels and units filled in."""
    if isinstance(axes, Axis) or not isinstance(axes, Sequence) or isinstance(axes, str):
        raise InputError("axes", f"must be a list of Axis, got {excerpt(axes)}")
    if not axes:
        raise InputError("axes", "a sweep needs at least one axis")
    out, seen = [], set()
    for ax in axes:
        if not isinstance(ax, Axis):
            raise InputError("axes", f"each must be an Axis, got {excerpt(ax)}")
        field = f"axis {ax.name}"
        if ax.name not in fields:
            raise InputError(field, f"unknown field; sweepable: {', '.join(fields)}")
        if ax.name in seen:
            raise InputError(field, "is given twice")
        seen.add(ax.name)
        label, unit, lo, hi, integer = fields[ax.name]
        if not ax.values or len(ax.values) > MAX_AXIS_VALUES:
            raise InputError(field, f"needs 1 … {MAX_AXIS_VALUES} values, got {len(ax.values)}")
        u = f" {unit}" if unit else ""
        for v in ax.values:
            if not math.isfinite(v) or v < lo or v > hi:
                raise InputError(field, f"value {v:g}{u} is outside the allowed range {range_text(lo, hi)}{u} "
                                        f"({label})")
            if integer and v != round(v):
                raise InputError(field, f"value {v:g} must be a whole number in {range_text(lo, hi)} ({label})")
        if len(set(ax.values)) != len(ax.values):
            raise InputError(field, "values must not repeat")
        out.append(Axis(ax.name, ax.values, label or ax.label, unit))
    return tuple(out)


def grid_size(axes: Sequence[Axis]) -> int:
    """Points of the full grid over ``axes`` (the product of their lengths)."""
    return math.prod(len(a.values) for a in axes)


def latin_hypercube(axes: Sequence[Axis], n: int, fields: Mapping[str, AxisField], seed: int = 0
                    ) -> list[dict[str, float]]:
    """``n`` points spread over the ranges ``[min, max]`` of ``axes`` by a Latin hypercube
    (``scipy.stats.qmc.LatinHypercube``: each axis's range cut into ``n`` equal strata, one point in each);
    whole-number fields are rounded. Seeded, so a definition re-runs to the same points."""
    from scipy.stats import qmc

    axes = check_axes(axes, fields)
    n = check_int("--lhs", n, 1, 100_000)
    seed = check_int("lhs_seed", seed, 0, 2**32 - 1)
    # SciPy 1.15 renamed the generator's keyword from ``seed`` to ``rng``; the declared minimum (1.13) has only
    # ``seed``: take whichever this SciPy has (the same generator either way, no deprecation warning)
    key = "rng" if "rng" in inspect.signature(qmc.LatinHypercube).parameters else "seed"
    unit = qmc.LatinHypercube(d=len(axes), **{key: np.random.default_rng(seed)}).random(n)
    pts = []
    for row in unit:
        pt = {}
        for a, x in zip(axes, row, strict=True):
            v = a.lo + x * (a.hi - a.lo)
            pt[a.name] = float(round(v)) if fields[a.name][4] else float(v)
        pts.append(pt)
    return pts
