"""Circular pits on the pinion's meshing flanks (docs/model.md §3, paper Section 2.1, Eqs. 5–7).

A :class:`Pit` is a circle on the flank of one pinion tooth, drawn on the developed flank whose
axes are the height ``x`` along the tooth centre line (measured from the root section, docs/model.md §2) and
the position ``z`` across the face width (from one end face). It is cut ``depth`` deep into the
loaded face. A :class:`PitLayout` holds the pits of every pinion tooth; it is frozen and hashable, so
the pipeline can cache on it, and it round-trips through JSON.

Units: the user-facing fields are in millimetres (``*_mm``), as a gear engineer writes them; the
stiffness layer converts to SI.

Validation (:func:`validate_layout`) refuses, with an :class:`~gearviz.errors.InputError` naming the
pit, anything the model cannot represent: non-positive radius or depth, a pit outside the face width,
a pit reaching below the base-circle section (the root-to-base block of Eqs. 2–4 has no pit terms) or
above the tip, two overlapping pits on one tooth (touching is allowed), and a depth that would leave no
material in a section it cuts (δ must stay below the section thickness 2h at the pit's top edge,
where the section is thinnest).

Presets (docs/model.md §3 table): pits 2 mm in diameter and 1 mm deep in rows centred on the pitch line, evenly
spaced and centred across the face width (row pitch L/n, so the centres sit at (i + ½)L/n); the severe
level's most damaged tooth has a second row of 18 centred 2 mm above the pitch line (**Resolved**, the
rows touch).

Pitted-area fraction: pit area over the meshing-flank area. The paper takes the flank as 194 mm²
(``PAPER_FLANK_AREA_MM2``), giving 3 pits 4.86 %, 9 pits 14.6 %, 18 pits 29.2 %, 36 pits 58.3 % (the
paper's rounding gives 4.87 % and 58.4 %). The flank area is a parameter; the geometric value
(flank height × face width) is :func:`flank_area_mm2`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from .errors import InputError, check_int, check_range, excerpt, parse_json
from .geometry import GearPair, PairGeometry

__all__ = [
    "Pit", "PitLayout", "LEVELS", "PAPER_FLANK_AREA_MM2", "preset_layout", "validate_layout",
    "pitted_area_fraction", "flank_area_mm2", "tooth_pit_arrays", "pit_row", "carry_layout",
]

PAPER_FLANK_AREA_MM2 = 194.0
#: Work bounds of one layout (the severe preset has 36 pits on its worst tooth, 96 in all).
MAX_PITS_PER_TOOTH = 200
MAX_PITS = 2000
_PIT_FIELDS = ("u_mm", "z_mm", "radius_mm", "depth_mm")
LEVELS = ("perfect", "slight", "moderate", "severe")

# docs/model.md §3 table: offset from the most damaged tooth n -> pits per row (a list: the severe tooth n has two rows)
_PRESETS: dict[str, dict[int, tuple[int, ...]]] = {
    "perfect": {},
    "slight": {-1: (3,), 0: (9,), 1: (3,)},
    "moderate": {-2: (3,), -1: (9,), 0: (18,), 1: (9,), 2: (3,)},
    "severe": {-3: (3,), -2: (9,), -1: (18,), 0: (18, 18), 1: (18,), 2: (9,), 3: (3,)},
}


@dataclass(frozen=True)
class Pit:
    """One circular pit (docs/model.md §3).

    Parameters
    ----------
    u_mm
        Height of the centre on the flank, along the tooth centre line from the root section [mm].
    z_mm
        Position of the centre across the face width, from one end face [mm].
    radius_mm
        Radius r [mm].
    depth_mm
        Depth δ into the loaded face [mm].
    """

    u_mm: float
    z_mm: float
    radius_mm: float = 1.0
    depth_mm: float = 1.0

    def __post_init__(self) -> None:
        # finite real numbers from the start, whoever builds the pit; their ranges depend on the gear pair
        # (validate_layout names them with the tooth and the pit)
        for k in _PIT_FIELDS:
            object.__setattr__(self, k, check_range(f"pit.{k}", getattr(self, k), unit=" mm"))

    def to_dict(self) -> dict[str, float]:
        return {"u_mm": self.u_mm, "z_mm": self.z_mm, "radius_mm": self.radius_mm, "depth_mm": self.depth_mm}

    @classmethod
    def from_dict(cls, d: Any, where: str = "pit") -> Pit:
        if not isinstance(d, Mapping):
            raise InputError(where, f"a pit must be an object with u_mm, z_mm, radius_mm, depth_mm; got {excerpt(d)}")
        missing = [k for k in _PIT_FIELDS if k not in d]
        if missing:
            raise InputError(where, f"missing key {missing[0]!r}; a pit needs u_mm, z_mm, radius_mm, depth_mm")
        extra = set(d) - set(_PIT_FIELDS)
        if extra:
            raise InputError(where, f"unknown keys {excerpt(sorted(map(str, extra)))}; a pit has u_mm, z_mm, radius_mm, "
                                    "depth_mm")
        # finite real numbers here; their ranges depend on the gear pair (validate_layout)
        return cls(**{k: check_range(f"{where}.{k}", d[k], -1e4, 1e4, unit=" mm") for k in _PIT_FIELDS})

    @property
    def area_mm2(self) -> float:
        return math.pi * self.radius_mm**2


@dataclass(frozen=True)
class PitLayout:
    """The pits of every pinion tooth: ``teeth[j]`` is the tuple of pits on tooth j (0-based).

    Tooth j enters mesh one mesh period after tooth j − 1; pinion angle 0 is where tooth 0 starts to
    mesh (docs/model.md §2 angle convention with tooth 0 = the paper's n − 3 for the default presets).
    """

    teeth: tuple[tuple[Pit, ...], ...]
    name: str = field(default="", compare=False)

    @classmethod
    def healthy(cls, Z1: int = 19, name: str = "perfect") -> PitLayout:
        return cls(teeth=tuple(() for _ in range(Z1)), name=name)

    @property
    def Z1(self) -> int:
        return len(self.teeth)

    @property
    def n_pits(self) -> int:
        return sum(len(t) for t in self.teeth)

    def with_tooth(self, j: int, pits: Iterable[Pit]) -> PitLayout:
        """A copy with tooth j's pits replaced."""
        j = check_int("tooth", j, 0, self.Z1 - 1)
        teeth = list(self.teeth)
        teeth[j] = tuple(pits)
        return PitLayout(teeth=tuple(teeth), name=self.name)

    def renamed(self, name: str) -> PitLayout:
        return PitLayout(teeth=self.teeth, name=name)

    # --- JSON round trip -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"name": self.name, "Z1": self.Z1,
                "teeth": {str(j): [p.to_dict() for p in pits] for j, pits in enumerate(self.teeth) if pits}}

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), **kw)

    @classmethod
    def from_dict(cls, d: Any) -> PitLayout:
        """The layout of :meth:`to_dict`'s shape; every size is bounded before anything is allocated."""
        if not isinstance(d, Mapping):
            raise InputError("layout", f"must be an object with 'Z1' and 'teeth', got {excerpt(d)}")
        if "Z1" not in d:
            raise InputError("Z1", "a pit layout needs an integer 'Z1' (number of pinion teeth)")
        lo, hi = GearPair.param["Z1"].bounds
        Z1 = check_int("Z1", d["Z1"], lo, hi)
        raw = d.get("teeth", {})
        if not isinstance(raw, Mapping):
            raise InputError("teeth", f"must map tooth index (0-based) to a list of pits, got {excerpt(raw)}")
        name = d.get("name", "")
        if not isinstance(name, str) or len(name) > 80:
            raise InputError("layout.name", f"must be a text of at most 80 characters, got {excerpt(name)}")
        teeth: list[tuple[Pit, ...]] = [() for _ in range(Z1)]
        total = 0
        for key, pits in raw.items():
            if not (isinstance(key, str) and key.isdecimal() and len(key) <= 4):
                raise InputError("teeth", f"tooth key {excerpt(key)} is not a tooth index in [0, {Z1 - 1}]")
            j = int(key)
            if not 0 <= j < Z1:
                raise InputError(f"tooth[{j}]", f"tooth index is outside the allowed range [0, {Z1 - 1}]")
            if not isinstance(pits, list | tuple):
                raise InputError(f"tooth[{j}]", f"must be a list of pits, got {excerpt(pits)}")
            total += len(pits)
            check_pit_counts(j, len(pits), total)
            teeth[j] = tuple(Pit.from_dict(p, where=f"tooth[{j}].pit[{k}]") for k, p in enumerate(pits))
        return cls(teeth=tuple(teeth), name=name)

    @classmethod
    def from_json(cls, text: str) -> PitLayout:
        return cls.from_dict(parse_json(text, "layout"))


def pit_row(n: int, u_mm: float, face_width_mm: float, radius_mm: float = 1.0, depth_mm: float = 1.0) -> tuple[Pit, ...]:
    """``n`` pits side by side across the face width, evenly spaced (pitch L/n) and centred (docs/model.md §3)."""
    p = face_width_mm / n
    return tuple(Pit(u_mm=u_mm, z_mm=(i + 0.5) * p, radius_mm=radius_mm, depth_mm=depth_mm) for i in range(n))


def preset_layout(level: str, geo: PairGeometry, n: int = 3, radius_mm: float = 1.0, depth_mm: float = 1.0,
                  second_row_offset_mm: float = 2.0) -> PitLayout:
    """The preset propagation of docs/model.md §3 with the most damaged tooth ``n`` (0-based, default 3).

    With the default ``n = 3`` the paper's tooth n − 3 is tooth 0, which starts to mesh at pinion angle 0,
    as Table 2 assumes. Rows are centred on the pitch line; the severe tooth n gets a second row
    ``second_row_offset_mm`` above it.
    """
    if level not in _PRESETS:
        raise InputError("level", f"{level!r} is not one of {', '.join(LEVELS)}")
    Z1 = geo.pinion.Z
    n = check_int("n", n, 0, Z1 - 1)
    pitch = geo.pinion.pitch_height * 1e3
    L = geo.L * 1e3
    layout = PitLayout.healthy(Z1, name=level)
    for off, rows in _PRESETS[level].items():
        pits: tuple[Pit, ...] = ()
        for k, count in enumerate(rows):
            pits += pit_row(count, pitch + k * second_row_offset_mm, L, radius_mm, depth_mm)
        layout = layout.with_tooth((n + off) % Z1, pits)
    return layout.renamed(level)


def flank_area_mm2(geo: PairGeometry) -> float:
    """Geometric area of the pinion's developed flank, (tip height − base height) × L [mm²]."""
    return (geo.pinion.tip_height - geo.pinion.base_height) * geo.L * 1e6


def pitted_area_fraction(layout: PitLayout, flank_area: float = PAPER_FLANK_AREA_MM2) -> np.ndarray:
    """Pitted area of each tooth as a fraction of the flank area (default the paper's 194 mm²)."""
    return np.array([sum(p.area_mm2 for p in pits) for pits in layout.teeth]) / flank_area


def check_pit_counts(tooth: int, on_tooth: int, total: int) -> None:
    """Refuse more than :data:`MAX_PITS_PER_TOOTH` pits on one tooth or :data:`MAX_PITS` in one layout."""
    if on_tooth > MAX_PITS_PER_TOOTH:
        raise InputError(f"tooth[{tooth}]", f"{on_tooth} pits on one tooth; at most {MAX_PITS_PER_TOOTH} are allowed")
    if total > MAX_PITS:
        raise InputError(f"tooth[{tooth}]", f"{total} pits in one layout; at most {MAX_PITS} are allowed")


def _check_number(where: str, v: float) -> None:
    check_range(where, v)


def validate_layout(layout: PitLayout, geo: PairGeometry) -> PitLayout:
    """Return ``layout`` unchanged if the model can represent it, else raise :class:`InputError`.

    Never clips silently. See the module docstring for the rules. Results are memoised per
    (layout, geometry), both being frozen.
    """
    _validate(layout, geo)
    return layout


@lru_cache(maxsize=1024)
def _validate(layout: PitLayout, geo: PairGeometry) -> None:
    Z1 = geo.pinion.Z
    if not isinstance(layout, PitLayout):
        raise InputError("layout", f"must be a PitLayout, got {type(layout).__name__}")
    if layout.Z1 != Z1:
        raise InputError("layout", f"has {layout.Z1} teeth but the pinion has Z1 = {Z1}")
    total = 0
    for j, pits in enumerate(layout.teeth):
        total += len(pits)
        check_pit_counts(j, len(pits), total)
    L = geo.L * 1e3
    base = geo.pinion.base_height * 1e3
    tip = geo.pinion.tip_height * 1e3
    tol = 1e-9
    for j, pits in enumerate(layout.teeth):
        for k, p in enumerate(pits):
            w = f"tooth[{j}].pit[{k}]"
            for name in ("u_mm", "z_mm", "radius_mm", "depth_mm"):
                _check_number(f"{w}.{name}", getattr(p, name))
            if p.radius_mm <= 0:
                raise InputError(f"{w}.radius_mm", f"radius {p.radius_mm:g} mm must be > 0")
            if p.depth_mm <= 0:
                raise InputError(f"{w}.depth_mm", f"depth {p.depth_mm:g} mm must be > 0")
            r_max = min(tip - base, L) / 2
            if p.radius_mm > r_max + tol:
                raise InputError(f"{w}.radius_mm", f"radius {p.radius_mm:g} mm does not fit on the flank: at most "
                                                   f"{r_max:.3f} mm (half the flank height, {tip - base:.3f} mm)")
            if p.z_mm - p.radius_mm < -tol or p.z_mm + p.radius_mm > L + tol:
                raise InputError(f"{w}.z_mm", f"pit spans {p.z_mm - p.radius_mm:.3f}–{p.z_mm + p.radius_mm:.3f} mm "
                                              f"across the face; it must lie within [0, {L:.3f}] mm "
                                              f"(centre in [{p.radius_mm:.3f}, {L - p.radius_mm:.3f}])")
            if p.u_mm - p.radius_mm < base - tol or p.u_mm + p.radius_mm > tip + tol:
                raise InputError(f"{w}.u_mm", f"pit spans heights {p.u_mm - p.radius_mm:.3f}–"
                                              f"{p.u_mm + p.radius_mm:.3f} mm; it must lie on the involute flank "
                                              f"[{base:.3f}, {tip:.3f}] mm "
                                              f"(centre in [{base + p.radius_mm:.3f}, {tip - p.radius_mm:.3f}])")
        if pits:
            tops = np.minimum([(p.u_mm + p.radius_mm) * 1e-3 for p in pits], geo.pinion.tip_height)
            thick = 2e3 * np.asarray(geo.pinion.half_thickness_at(tops))
            for k, p in enumerate(pits):
                if p.depth_mm >= thick[k]:
                    raise InputError(f"tooth[{j}].pit[{k}].depth_mm",
                                     f"depth {p.depth_mm:g} mm would cut through the tooth: the section at the "
                                     f"pit's top edge is {thick[k]:.3f} mm thick; allowed (0, {thick[k]:.3f}) mm")
        for a in range(len(pits)):
            for b in range(a + 1, len(pits)):
                p, q = pits[a], pits[b]
                d = math.hypot(p.u_mm - q.u_mm, p.z_mm - q.z_mm)
                if d < p.radius_mm + q.radius_mm - 1e-6:
                    raise InputError(f"tooth[{j}].pit[{b}]", f"overlaps pit[{a}] (centres {d:.3f} mm apart, radii sum "
                                                             f"{p.radius_mm + q.radius_mm:.3f} mm); pits must not overlap")


def tooth_pit_arrays(pits: Sequence[Pit]) -> tuple[tuple[float, float, float], ...]:
    """Canonical, hashable stiffness key of one tooth: sorted (u, r, δ) in metres.

    The position across the face width does not enter Eqs. 1–7 (only the summed chord ΔL does), so
    moving a pit sideways leaves the key, and the cached stiffness, unchanged.
    """
    return tuple(sorted((p.u_mm * 1e-3, p.radius_mm * 1e-3, p.depth_mm * 1e-3) for p in pits))


def carry_layout(layout: PitLayout, old: PairGeometry, new: PairGeometry, n: int = 3) -> PitLayout:
    """``layout`` carried over from gear pair ``old`` to ``new`` (the dashboard's gear-pair edits).

    A preset layout (§3 of docs/model.md, most damaged tooth ``n``) is rebuilt for the new geometry, its rows
    following the new pitch line and face width; any other layout keeps its pits, teeth beyond the new Z1 dropped and
    new teeth healthy (the result is validated when its scenario is built). A layout with pits on teeth the new
    pinion does not have is refused (:class:`InputError` on ``Z1``), never cut silently.
    """
    if old == new:
        return layout
    for level in LEVELS:
        try:
            if layout.teeth == preset_layout(level, old, n=n).teeth:
                return preset_layout(level, new, n=min(n, new.pinion.Z - 1)).renamed(layout.name)
        except InputError:
            break
    z1 = new.pinion.Z
    lost = [j + 1 for j, pits in enumerate(layout.teeth[z1:], start=z1) if pits]
    if lost:
        shown = ", ".join(map(str, lost[:5])) + (" …" if len(lost) > 5 else "")
        raise InputError("Z1", f"condition '{layout.name}' has pits on tooth {shown}, which a pinion of Z1 = {z1} does "
                               f"not have: remove those pits or reset the condition to a preset first, or keep Z1 ≥ "
                               f"{lost[-1]}")
    teeth = tuple(layout.teeth[:z1]) + tuple(() for _ in range(max(0, z1 - layout.Z1)))
    return PitLayout(teeth=teeth, name=layout.name)
