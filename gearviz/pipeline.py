"""The one cached chain: gear pair + layouts → stiffness → simulation → signals → features → ranking.

A :class:`Scenario` is the whole "what if?" of one user: the gear pair, the health conditions (named pit
layouts, with optional labels), the dynamic model's settings, the noise (SNR, seeds) and the signal
options. It is frozen, hashable and round-trips through JSON (for links and downloads).

:class:`Pipeline` evaluates it stage by stage, each stage cached by exactly the inputs it depends on:

=============  ====================================================================  ==========================
stage          key                                                                   recomputed when
=============  ====================================================================  ==========================
stiffness      (geometry, per-tooth pit keys) – per tooth inside :mod:`.stiffness`    a tooth's pits change
simulation     (geometry, pit keys of that condition, :class:`DynamicsParams`)         pair, dynamics, its pits
signals        (simulation key, SNR, seed, harmonics, sideband orders, noise ref.)     + noise or signal options
features       (signal keys of all conditions, healthy index)                         any of the above
ranking        (features, labels) – cheap, not cached                                 labels or features
=============  ====================================================================  ==========================

So a change of SNR re-runs noise → features → ranking only, and editing one condition's pits re-simulates
that condition only. The caches are bounded in entries and bytes (:class:`~gearviz.cache.BoundedCache`)
and shared by every user of one :class:`Pipeline` (the dashboard uses :func:`shared_pipeline`).

The first condition is the healthy reference: the starred gear metrics (docs/model.md §7) use its record and the
normalised trend (Eq. 20) runs from the first to the last condition.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np

from .cache import BoundedCache
from .dynamics import DynamicsConfig, DynamicsParams, DynamicsResult
from .dynamics import simulate as simulate_dynamics
from .errors import InputError, check_int, check_range, excerpt, parse_json
from .features import FEATURE_NAMES, feature_matrix
from .geometry import GearPair, PairGeometry, derive
from .params import check_param
from .pitting import LEVELS, PAPER_FLANK_AREA_MM2, PitLayout, pitted_area_fraction, preset_layout, validate_layout
from .ranking import FeatureScore, check_labels, rank_features
from .signals import (
    SIGNAL_KEYS,
    SIGNAL_LABELS,
    SNR_RANGE_DB,
    SignalSet,
    check_signal_options,
    make_signals,
    noise_reference_var,
    unit_noise,
    with_noise,
)
from .stiffness import MeshStiffness, mean_healthy_stiffness, mesh_stiffness

__all__ = ["Condition", "Scenario", "Pipeline", "StudyResult", "FeatureScore", "shared_pipeline",
           "default_conditions", "PAIR_FIELDS", "DYNAMICS_FIELDS", "NOISE_REFERENCES", "negligible_features"]

PAIR_FIELDS: tuple[str, ...] = tuple(n for n in GearPair.param if n != "name")
DYNAMICS_FIELDS: tuple[str, ...] = tuple(n for n in DynamicsConfig.param if n not in ("name", "zeta"))

Progress = Callable[[str, float], None]

#: Per-scenario limits (also the per-session limits of a shared server, docs/deploy.md).
MAX_CONDITIONS = 12
MAX_SEEDS = 64

#: What the SNR of the added noise refers to (docs/model.md §6): ``"each"`` condition's own RAW variance (the
#: paper's reading, the default) or the first (healthy) condition's, the same absolute noise for every condition.
NOISE_REFERENCES: tuple[str, ...] = ("each", "reference")
MAX_NAME_CHARS = 40
#: Largest total analysed: samples per record × conditions × noise seeds.
MAX_WORK_SAMPLES = 40_000_000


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


@lru_cache(maxsize=64)
def _kbar(geo: PairGeometry) -> float:
    return mean_healthy_stiffness(geo)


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
    zeta: float = 0.07
    dynamics: tuple[tuple[str, Any], ...] = ()
    snr_db: float | None = None
    seeds: int = 1
    seed: int = 0
    n_harmonics: int | None = None
    noise_reference: str = "each"
    sideband_orders: int = 1
    flank_area_mm2: float = PAPER_FLANK_AREA_MM2

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "pair", _freeze(self.pair, GearPair, PAIR_FIELDS, "pair"))
        set_(self, "dynamics", _freeze(self.dynamics, DynamicsConfig, DYNAMICS_FIELDS, "dynamics"))
        set_(self, "zeta", check_param(DynamicsConfig, "zeta", self.zeta))
        if self.snr_db is not None:
            set_(self, "snr_db", check_range("snr_db", self.snr_db, *SNR_RANGE_DB, unit=" dB"))
        set_(self, "seeds", check_int("seeds", self.seeds, 1, MAX_SEEDS))
        set_(self, "seed", check_int("seed", self.seed, 0, 2**31))
        if not isinstance(self.noise_reference, str) or self.noise_reference not in NOISE_REFERENCES:
            raise InputError("noise_reference", "must be 'each' (the noise scaled to each condition's own variance, "
                                                "the paper's) or 'reference' (to the first, healthy condition's), got "
                                                f"{excerpt(self.noise_reference)}")
        n_h, orders = check_signal_options(self.n_harmonics, self.sideband_orders)
        set_(self, "n_harmonics", n_h)
        set_(self, "sideband_orders", orders)
        set_(self, "flank_area_mm2", check_range("flank_area_mm2", self.flank_area_mm2, 0.01, 1e6, unit=" mm²"))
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


@dataclass(frozen=True, eq=False)
class StudyResult:
    """Everything the views show for one scenario."""

    scenario: Scenario
    stiffness: tuple[MeshStiffness, ...]
    records: tuple[DynamicsResult, ...]
    signals: tuple[tuple[SignalSet, ...], ...]   # [seed][condition]
    features: np.ndarray                          # (n_seeds, 114, n_conditions)
    labels: np.ndarray
    ranking: tuple[FeatureScore, ...]

    @property
    def feature_names(self) -> tuple[str, ...]:
        return FEATURE_NAMES

    @property
    def mean_features(self) -> np.ndarray:
        return self.features.mean(axis=0)

    @property
    def negligible(self) -> frozenset[str]:
        """Features zero by construction, their values round-off (:func:`negligible_features`; unscored)."""
        return frozenset(f for f, z in zip(FEATURE_NAMES, negligible_features(self.features), strict=True) if z)


def _combine(per_seed: list[list[FeatureScore]], mean_scores: list[FeatureScore]) -> tuple[FeatureScore, ...]:
    pcc = {}
    for scores in per_seed:
        for s in scores:
            pcc.setdefault(s.feature, []).append(s.pcc)
    rows = []
    for s in mean_scores:
        vals = pcc.get(s.feature, [])
        ok = [v for v in vals if v is not None]
        if s.pcc is None or len(ok) < len(vals):
            rows.append(FeatureScore(s.feature, None, None, None,
                                     reason=s.reason or "no score for some noise seeds (not finite or constant)"))
        else:
            rows.append(replace(s, pcc_mean=float(np.mean(ok)), pcc_std=float(np.std(ok)) if len(ok) > 1 else 0.0))
    scored = sorted((r for r in rows if r.pcc is not None), key=lambda r: -abs(r.pcc_mean))
    return tuple(scored + [r for r in rows if r.pcc is None])


_MEAN_ROWS = np.array([FEATURE_NAMES.index(f"{SIGNAL_LABELS[k]}-F3") for k in SIGNAL_KEYS])
_RMS_ROWS = np.array([FEATURE_NAMES.index(f"{SIGNAL_LABELS[k]}-F21") for k in SIGNAL_KEYS])


def negligible_features(feats: np.ndarray, rel: float = 1e-9) -> np.ndarray:
    """Features that are zero by construction: the mean (F3) of the four zero-mean signals (RAW has its mean
    removed, RES/DIFF/FSB have no DC bin, docs/model.md §6–§7), flagged where |F3| ≤ ``rel`` × RMS in every record."""
    out = np.zeros(len(FEATURE_NAMES), bool)
    f = np.asarray(feats).reshape(-1, len(FEATURE_NAMES), feats.shape[-1])
    out[_MEAN_ROWS] = np.all(np.abs(f[:, _MEAN_ROWS]) <= rel * np.abs(f[:, _RMS_ROWS]), axis=(0, 2))
    return out


class Pipeline:
    """Cached evaluation of :class:`Scenario` objects (see the module docstring)."""

    def __init__(self, max_bytes: int = 768 * 2**20) -> None:
        self.sims = BoundedCache(max_entries=128, max_bytes=max_bytes // 2, name="simulation")
        self.sigs = BoundedCache(max_entries=512, max_bytes=max_bytes // 2, name="signals")
        self.feats = BoundedCache(max_entries=512, max_bytes=64 * 2**20, name="features")
        self.stiff = BoundedCache(max_entries=512, max_bytes=32 * 2**20, name="stiffness")
        self._ref_var: tuple[DynamicsResult, float] | None = None

    # --- stages, keyed by their inputs (the API calls these directly; a Scenario delegates to them) -----
    def pair_stiffness(self, geo: PairGeometry, layout: PitLayout) -> MeshStiffness:
        """k_t(θ) of the pair with ``layout`` (cached here, and per tooth inside :mod:`.stiffness`)."""
        return self.stiff.get_or_compute((geo, layout), lambda: mesh_stiffness(geo, validate_layout(layout, geo)))

    def _record_key(self, geo: PairGeometry, layout: PitLayout, dyn: DynamicsParams) -> tuple:
        return (geo, self.pair_stiffness(geo, layout).keys, dyn)

    def _signal_key(self, geo: PairGeometry, layout: PitLayout, dyn: DynamicsParams, snr_db: float | None,
                    seed: int | None, n_harmonics: int | None, sideband_orders: int,
                    noise_ref_var: float | None = None) -> tuple:
        return (self._record_key(geo, layout, dyn), snr_db, seed, n_harmonics, sideband_orders,
                None if snr_db is None else noise_ref_var)

    def record(self, geo: PairGeometry, layout: PitLayout, dyn: DynamicsParams) -> DynamicsResult:
        """The steady-state record of one condition, cached by (geometry, per-tooth pit keys, ``dyn``)."""
        return self.sims.get_or_compute(self._record_key(geo, layout, dyn),
                                        lambda: simulate_dynamics(self.pair_stiffness(geo, layout), _kbar(geo), dyn))

    def signals(self, geo: PairGeometry, layout: PitLayout, dyn: DynamicsParams, snr_db: float | None = None,
                seed: int | None = None, n_harmonics: int | None = None, sideband_orders: int = 1,
                noise_ref_var: float | None = None) -> SignalSet:
        """RAW/RES/DIFF/FSB of one condition (docs/model.md §6), cached by the record key and the options.

        ``seed=None`` stands for seed 0 (the seed only matters with noise). ``noise_ref_var`` [m²] is the
        variance the SNR refers to (``None``: this condition's own RAW; see :data:`NOISE_REFERENCES`).
        """
        key = self._signal_key(geo, layout, dyn, snr_db, seed, n_harmonics, sideband_orders, noise_ref_var)
        s = 0 if seed is None else seed

        def compute() -> SignalSet:
            r = self.record(geo, layout, dyn)
            if snr_db is None:
                return make_signals(r.t, r.theta, r.y1, n_rev=r.n_rev, Z1=geo.pinion.Z, seed=s,
                                    n_harmonics=n_harmonics, sideband_orders=sideband_orders)
            # the clean set and the seed's unit noise are cached: a new SNR (or noise reference) only adds them
            clean = self.signals(geo, layout, dyn, None, None, n_harmonics, sideband_orders)
            noise = self.sigs.get_or_compute(
                ("unit noise", self._record_key(geo, layout, dyn), s, n_harmonics, sideband_orders),
                lambda: unit_noise(r.theta, r.n_rev, geo.pinion.Z, s, n_harmonics, sideband_orders))
            return with_noise(clean, noise, snr_db, noise_ref_var)
        return self.sigs.get_or_compute(key, compute)

    # --- the same stages for condition ``i`` of a scenario --------------------------------------------
    def stiffness(self, sc: Scenario, i: int) -> MeshStiffness:
        return self.pair_stiffness(sc.geometry(), sc.conditions[i].layout)

    def simulation(self, sc: Scenario, i: int) -> DynamicsResult:
        return self.record(sc.geometry(), sc.conditions[i].layout, sc.dynamics_params())

    def noise_ref_var(self, sc: Scenario) -> float | None:
        """The variance the scenario's SNR refers to [m²]: the first (healthy) condition's RAW variance with
        ``noise_reference="reference"`` and noise; ``None`` (each condition's own) otherwise."""
        if sc.snr_db is None or sc.noise_reference == "each":
            return None
        rec = self.simulation(sc, 0)
        memo = self._ref_var   # (record, its variance): asked per condition and seed, computed once per record
        if memo is None or memo[0] is not rec:
            memo = self._ref_var = (rec, noise_reference_var(rec.y1))
        return memo[1]

    def _sig_key(self, sc: Scenario, i: int, seed: int | None) -> tuple:
        return self._signal_key(sc.geometry(), sc.conditions[i].layout, sc.dynamics_params(), sc.snr_db, seed,
                                sc.n_harmonics, sc.sideband_orders, self.noise_ref_var(sc))

    def signal_set(self, sc: Scenario, i: int, seed: int | None = None) -> SignalSet:
        return self.signals(sc.geometry(), sc.conditions[i].layout, sc.dynamics_params(), sc.snr_db, seed,
                            sc.n_harmonics, sc.sideband_orders, self.noise_ref_var(sc))

    def feature_values(self, sc: Scenario, seed: int | None = None) -> np.ndarray:
        """The (114, n_conditions) feature matrix of one noise realisation."""
        keys = tuple(self._sig_key(sc, i, seed) for i in range(len(sc.conditions)))

        def compute() -> np.ndarray:
            sets = [self.signal_set(sc, i, seed) for i in range(len(sc.conditions))]
            return feature_matrix(sets, sets[0].fs, healthy_index=0)
        return self.feats.get_or_compute(keys, compute)

    def run(self, sc: Scenario, progress: Progress | None = None) -> StudyResult:
        """Evaluate every stage of ``sc`` (cached), reporting ``progress(stage, fraction)``."""
        say = progress or (lambda stage, frac: None)
        n = len(sc.conditions)
        labels = sc.labels()
        stiff = tuple(self.stiffness(sc, i) for i in range(n))
        records = []
        for i in range(n):
            say(f"simulating {sc.conditions[i].name}", i / (n + 1))
            records.append(self.simulation(sc, i))
        seeds = sc.noise_seeds()
        say("signals and features", n / (n + 1))
        sigs = tuple(tuple(self.signal_set(sc, i, s) for i in range(n)) for s in seeds)
        feats = np.stack([self.feature_values(sc, s) for s in seeds])
        zero = negligible_features(feats)
        per_seed = [rank_features(FEATURE_NAMES, f, labels, zero) for f in feats]
        mean_scores = rank_features(FEATURE_NAMES, feats.mean(axis=0), labels, zero)
        say("done", 1.0)
        return StudyResult(scenario=sc, stiffness=stiff, records=tuple(records), signals=sigs, features=feats,
                           labels=labels, ranking=_combine(per_seed, mean_scores))

    def clear(self) -> None:
        for c in (self.sims, self.sigs, self.feats, self.stiff):
            c.clear()
        self._ref_var = None


_SHARED: Pipeline | None = None


def shared_pipeline() -> Pipeline:
    """The process-wide pipeline whose caches all sessions of a server share."""
    global _SHARED
    if _SHARED is None:
        _SHARED = Pipeline()
    return _SHARED

