"""A scenario: the whole "what if?" of one user, and the schema of its settings.

A :class:`Scenario` holds the gear pair (overrides of :class:`~gearviz.geometry.GearPair`), the health conditions
(named pit layouts, with optional labels), the dynamic model's settings (overrides of
:class:`~gearviz.dynamics.DynamicsConfig`), the noise (SNR, seeds) and the signal options
(:class:`ScenarioOptions`). It is frozen, hashable and round-trips through JSON (for links and downloads); every
value is checked against its parameter's schema when the scenario is built, where input enters (API, CLI, link,
widget), and :class:`~gearviz.pipeline.Pipeline` trusts it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
import param

from .dynamics import DynamicsConfig, DynamicsParams
from .errors import InputError, check_range, excerpt, parse_json
from .geometry import GearPair, PairGeometry, derive
from .params import COMMON, Integer, Number, check_param, schema_fields
from .pitting import LEVELS, PAPER_FLANK_AREA_MM2, PitLayout, pitted_area_fraction, preset_layout, validate_layout
from .ranking import check_labels
from .signals import SignalOptions

__all__ = ["Condition", "Scenario", "ScenarioOptions", "default_conditions", "PAIR_FIELDS", "DYNAMICS_FIELDS",
           "NOISE_REFERENCES", "MAX_CONDITIONS", "MAX_SEEDS"]

#: The gear-pair and dynamics fields a scenario overrides (ζ is a scenario field of its own).
PAIR_FIELDS: tuple[str, ...] = schema_fields(GearPair)
DYNAMICS_FIELDS: tuple[str, ...] = tuple(n for n in schema_fields(DynamicsConfig) if n != "zeta")

#: Per-scenario limits (also the per-session limits of a shared server, docs/deploy.md).
MAX_CONDITIONS = 12
MAX_SEEDS = 64

#: What the SNR of the added noise refers to (docs/model.md §6): ``"each"`` condition's own RAW variance (the
#: paper's reading, the default) or the first (healthy) condition's, the same absolute noise for every condition.
NOISE_REFERENCES: tuple[str, ...] = ("each", "reference")
MAX_NAME_CHARS = 40
#: Largest total analysed: samples per record × conditions × noise seeds.
MAX_WORK_SAMPLES = 40_000_000


class ScenarioOptions(SignalOptions):
    """The settings of a scenario beside its pair, dynamics and conditions: noise, signal options, labels."""

    seeds = Integer(1, bounds=(1, MAX_SEEDS), label="noise seeds", precedence=COMMON,
                    doc="Number of noise realisations averaged by the ranking; ignored without noise")
    noise_reference = param.Selector(default="each", objects=list(NOISE_REFERENCES), label="noise reference",
                                     precedence=COMMON,
                                     doc="What the SNR refers to: 'each' condition's own RAW variance (the paper's) "
                                         "or the first (healthy) condition's ('reference'), the same absolute noise "
                                         "for every condition")
    flank_area_mm2 = Number(PAPER_FLANK_AREA_MM2, bounds=(0.01, 1e6), unit="mm²", label="flank area for labels [mm²]",
                            doc="Flank area the pitted-area labels divide by (the paper: 194 mm²)")


_OPTIONS: tuple[str, ...] = schema_fields(ScenarioOptions)


def _option(name: str) -> Any:
    """A dataclass default from the schema."""
    return ScenarioOptions.param[name].default


@dataclass(frozen=True)
class Condition:
    """One health condition of the propagation: a name, a pit layout and an optional damage label."""

    name: str
    layout: PitLayout
    label: float | None = None

    def to_dict(self) -> dict:
        return {"name": self.name, "label": self.label, "layout": self.layout.to_dict()}

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip() or len(self.name) > MAX_NAME_CHARS:
            raise InputError("condition name", f"must be a non-empty text of at most {MAX_NAME_CHARS} characters, "
                                               f"got {excerpt(self.name)}")
        if not isinstance(self.layout, PitLayout):
            raise InputError(f"{self.name}.layout", f"must be a PitLayout, got {type(self.layout).__name__}")
        if self.label is not None:
            object.__setattr__(self, "label", check_range(f"{self.name}.label", self.label))

    @classmethod
    def from_dict(cls, d: Any, where: str = "condition") -> Condition:
        if not isinstance(d, Mapping):
            raise InputError(where, f"must be an object with 'name', 'layout' and optionally 'label', got {excerpt(d)}")
        unknown = set(d) - {"name", "label", "layout"}
        if unknown:
            raise InputError(where, f"unknown keys {excerpt(sorted(map(str, unknown)))}; allowed: name, label, layout")
        if "name" not in d or "layout" not in d:
            raise InputError(where, "a condition needs a 'name' and a 'layout'")
        name = d["name"]
        if not isinstance(name, str):
            raise InputError(f"{where}.name", f"must be a text, got {excerpt(name)}")
        layout = d["layout"]
        if not isinstance(layout, Mapping):
            raise InputError(f"{name}.layout", f"must be an object with 'Z1' and 'teeth', got {excerpt(layout)}")
        try:
            lay = PitLayout.from_dict(layout)
        except InputError as e:
            raise InputError(f"{name}.{e.field}", e.message) from None
        return cls(name=name, layout=lay, label=d.get("label"))

@lru_cache(maxsize=64)
def _geometry(pair: tuple[tuple[str, Any], ...]) -> PairGeometry:
    return derive(**dict(pair))


@lru_cache(maxsize=256)
def _dynamics(dynamics: tuple[tuple[str, Any], ...], zeta: float, geo: PairGeometry) -> DynamicsParams:
    return DynamicsConfig(**dict(dynamics), zeta=zeta).snapshot(geo)


def default_conditions(geo: PairGeometry | None = None, n: int = 3) -> tuple[Condition, ...]:
    """perfect → slight → moderate → severe (docs/model.md §3 presets) with the most damaged tooth ``n``."""
    geo = geo or derive()
    return tuple(Condition(lvl, preset_layout(lvl, geo, n=n)) for lvl in LEVELS)


def _freeze(d: Any, owner: type, allowed: Sequence[str], what: str) -> tuple[tuple[str, Any], ...]:
    """Overrides as a sorted tuple of (field, value), each checked against ``owner``'s parameter schema."""
    if d is None:
        return ()
    try:
        items = dict(d)
    except (TypeError, ValueError):
        raise InputError(what, f"must map field names to values, got {excerpt(d)}") from None
    out = {}
    for k, v in items.items():
        if k not in allowed:
            raise InputError(f"{what}.{str(k)[:24]}", f"unknown field; allowed: {', '.join(allowed)}")
        out[k] = check_param(owner, k, v)
    return tuple(sorted(out.items()))


@dataclass(frozen=True)
class Scenario:
    """Everything one analysis depends on. Frozen and hashable; build variants with :meth:`replace`.

    Parameters
    ----------
    pair
        Overrides of :class:`~gearviz.geometry.GearPair` fields (Table 1 defaults otherwise).
    conditions
        The health conditions, healthy reference first (default: the four docs/model.md §3 presets).
    zeta
        Mesh damping ratio ζ (docs/model.md §5.2).
    dynamics
        Overrides of the other :class:`~gearviz.dynamics.DynamicsConfig` fields.
    snr_db
        Signal-to-noise ratio of the added white noise [dB]; ``None``: no noise (docs/model.md §6).
    seeds, seed
        Number of noise realisations and the first seed (seeds ``seed … seed + seeds − 1``); ignored
        without noise.
    noise_reference
        What the SNR refers to (:data:`NOISE_REFERENCES`): ``"each"`` (default, the paper's) scales the noise to
        each condition's own RAW variance; ``"reference"`` to the first (healthy) condition's, so every
        condition gets the same absolute noise (docs/model.md §6).
    n_harmonics, sideband_orders
        Signal options of :func:`gearviz.signals.make_signals`.
    flank_area_mm2
        Flank area of the pitted-area labels (paper: 194 mm²).
    """

    pair: tuple[tuple[str, Any], ...] = ()
    conditions: tuple[Condition, ...] = field(default_factory=default_conditions)
    zeta: float = DynamicsConfig.param["zeta"].default
    dynamics: tuple[tuple[str, Any], ...] = ()
    snr_db: float | None = _option("snr_db")
    seeds: int = _option("seeds")
    seed: int = _option("seed")
    n_harmonics: int | None = _option("n_harmonics")
    noise_reference: str = _option("noise_reference")
    sideband_orders: int = _option("sideband_orders")
    flank_area_mm2: float = _option("flank_area_mm2")

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "pair", _freeze(self.pair, GearPair, PAIR_FIELDS, "pair"))
        set_(self, "dynamics", _freeze(self.dynamics, DynamicsConfig, DYNAMICS_FIELDS, "dynamics"))
        set_(self, "zeta", check_param(DynamicsConfig, "zeta", self.zeta))
        for name in _OPTIONS:
            set_(self, name, check_param(ScenarioOptions, name, getattr(self, name)))
        if not isinstance(self.conditions, list | tuple):
            raise InputError("conditions", f"must be a list of health conditions, got {excerpt(self.conditions)}")
        set_(self, "conditions", tuple(self.conditions))
        n = len(self.conditions)
        if not 3 <= n <= MAX_CONDITIONS:
            raise InputError("conditions", f"need at least 3 (and at most {MAX_CONDITIONS}) health conditions to "
                                           f"rank features, got {n}")
        for c in self.conditions:
            if not isinstance(c, Condition):
                raise InputError("conditions", f"each must be a Condition, got {excerpt(c)}")
        names = [c.name for c in self.conditions]
        if len(set(names)) != len(names):
            raise InputError("conditions", f"condition names must be unique, got {excerpt(names, 120)}")
        # the pair, the dynamics and every layout against their bounds now (memoised), not at the first run
        geo = self.geometry()
        for c in self.conditions:
            try:
                validate_layout(c.layout, geo)
            except InputError as e:
                raise InputError(f"{c.name}.{e.field}", e.message) from None
        samples = self.dynamics_params().n_samples
        work = samples * n * self.seeds
        if work > MAX_WORK_SAMPLES:
            raise InputError("seeds", f"{n} conditions × {self.seeds} seeds × {samples:,} samples per record = "
                                      f"{work:,} samples to analyse, more than the limit {MAX_WORK_SAMPLES:,}: "
                                      "use fewer seeds or conditions, or a shorter record (n_rev, fs)")

    def replace(self, **changes: Any) -> Scenario:
        return replace(self, **changes)

    # --- derived inputs ----------------------------------------------------------------------------
    def geometry(self) -> PairGeometry:
        return _geometry(self.pair)

    def dynamics_params(self) -> DynamicsParams:
        return _dynamics(self.dynamics, self.zeta, self.geometry())

    def labels(self) -> np.ndarray:
        """Per-condition labels: given ones, else the largest pitted-area fraction of any tooth (docs/model.md §8)."""
        lab = [c.label if c.label is not None else float(pitted_area_fraction(c.layout, self.flank_area_mm2).max())
               for c in self.conditions]
        if np.ptp(lab) == 0 and any(c.label is None for c in self.conditions):
            raise InputError("conditions", "every condition has the same damage label (largest pitted area of a "
                                           "tooth): pit some condition more, or give labels")
        return check_labels(lab, len(lab))

    def noise_seeds(self) -> tuple[int | None, ...]:
        return (None,) if self.snr_db is None else tuple(self.seed + i for i in range(self.seeds))

    # --- JSON ----------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"pair": dict(self.pair), "conditions": [c.to_dict() for c in self.conditions], "zeta": self.zeta,
                "dynamics": dict(self.dynamics), "snr_db": self.snr_db, "seeds": self.seeds, "seed": self.seed,
                "n_harmonics": self.n_harmonics, "sideband_orders": self.sideband_orders,
                "flank_area_mm2": self.flank_area_mm2, "noise_reference": self.noise_reference}

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), **kw)

    @classmethod
    def from_dict(cls, d: Any) -> Scenario:
        if not isinstance(d, Mapping):
            raise InputError("scenario", f"must be a JSON object of scenario fields, got {excerpt(d)}")
        kw = dict(d)
        unknown = set(kw) - {f for f in cls.__dataclass_fields__}
        if unknown:
            raise InputError("scenario", f"unknown keys {excerpt(sorted(map(str, unknown)), 120)}")
        for key in ("pair", "dynamics"):
            if key in kw and not isinstance(kw[key], Mapping):
                raise InputError(key, f"must be an object of field: value, got {excerpt(kw[key])}")
        if "conditions" in kw:
            conds = kw["conditions"]
            if not isinstance(conds, list):
                raise InputError("conditions", f"must be a list of health conditions, got {excerpt(conds)}")
            if not 3 <= len(conds) <= MAX_CONDITIONS:
                raise InputError("conditions", f"need at least 3 (and at most {MAX_CONDITIONS}) health conditions, "
                                               f"got {len(conds)}")
            kw["conditions"] = tuple(Condition.from_dict(c, where=f"conditions[{i}]") for i, c in enumerate(conds))
        return cls(**kw)

    @classmethod
    def from_json(cls, text: str) -> Scenario:
        return cls.from_dict(parse_json(text, "scenario"))
