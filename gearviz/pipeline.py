"""The one cached chain: gear pair + layouts → stiffness → simulation → signals → features → ranking.

A :class:`~gearviz.scenario.Scenario` is the whole "what if?" of one user (the gear pair, the health conditions, the
dynamic model's settings, the noise and the signal options), checked against its schema when it is built.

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

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from .cache import BoundedCache
from .dynamics import DynamicsParams, DynamicsResult
from .dynamics import simulate as simulate_dynamics
from .features import FEATURE_NAMES, feature_matrix
from .geometry import PairGeometry
from .pitting import PitLayout, validate_layout
from .ranking import FeatureScore, rank_features
from .scenario import Scenario
from .signals import SIGNAL_KEYS, SIGNAL_LABELS, SignalSet, make_signals, noise_reference_var, unit_noise, with_noise
from .stiffness import MeshStiffness, mean_healthy_stiffness, mesh_stiffness

__all__ = ["Pipeline", "StudyResult", "FeatureScore", "shared_pipeline", "negligible_features"]

Progress = Callable[[str, float], None]


@lru_cache(maxsize=64)
def _kbar(geo: PairGeometry) -> float:
    return mean_healthy_stiffness(geo)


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

