"""Feature ranking against damage labels (docs/model.md §8, paper Eqs. 19–20).

* Pearson correlation coefficient (Eq. 19) of each feature's values over the health conditions with the
  labels — the primary score, ranked by |PCC|;
* Spearman's rank correlation (``scipy.stats.spearmanr``) and a monotonicity score
  ``Mon = |#(Δv > 0) − #(Δv < 0)| / (n − 1)`` over the conditions in label order (Coble & Hines 2009;
  1 for a strictly monotone trend, 0 for a trend that rises as often as it falls);
* the normalised trend ``(V − V_perfect)/(V_severe − V_perfect)`` for display (Eq. 20), the first and last
  conditions standing for perfect and severe.

A feature that is constant over the conditions, or has a non-finite value, gets no score (``None``) and a
``reason`` — never a NaN in the ranking. Labels must be finite, one per condition, and not all equal.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .errors import InputError, excerpt

__all__ = ["FeatureScore", "Score", "check_labels", "rank_features", "normalised_trend", "monotonicity",
           "monotonicity_rows", "pearson", "average_ranks"]


@dataclass(frozen=True)
class FeatureScore:
    """The scores of one feature; ``pcc`` etc. are ``None`` when ``reason`` says why there is none.

    ``pcc``, ``spearman``, ``monotonicity`` score one set of values (:func:`rank_features`: the given ones; a
    study: the seed-mean features); ``pcc_mean``, ``pcc_std`` are the mean and spread of the PCC over noise
    seeds where a study has them (:class:`gearviz.pipeline.Pipeline`), else ``None``.
    """

    feature: str
    pcc: float | None
    spearman: float | None
    monotonicity: float | None
    pcc_mean: float | None = None
    pcc_std: float | None = None
    reason: str = ""

    def to_dict(self) -> dict:
        return {"feature": self.feature, "pcc": self.pcc, "spearman": self.spearman,
                "monotonicity": self.monotonicity, "pcc_mean": self.pcc_mean, "pcc_std": self.pcc_std,
                **({"reason": self.reason} if self.reason else {})}


#: The former name of :class:`FeatureScore` (one type).
Score = FeatureScore


def check_labels(labels: Sequence[float], n_conditions: int) -> np.ndarray:
    """Labels as a float array, or :class:`InputError` (wrong length, non-finite, all equal)."""
    try:
        y = np.asarray(labels, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError("labels", f"must be numbers, got {excerpt(labels)}") from None
    if y.ndim != 1 or len(y) != n_conditions:
        raise InputError("labels", f"need one label per health condition ({n_conditions}), got {y.size}")
    if n_conditions < 3:
        raise InputError("labels", f"a correlation over fewer than 3 conditions is meaningless; got {n_conditions}")
    if not np.all(np.isfinite(y)):
        raise InputError("labels", f"every label must be a finite number, got {excerpt(list(labels), 120)}")
    if y.max() == y.min():
        raise InputError("labels", "all labels are equal: the correlation with them is undefined")
    return y


def pearson(v: np.ndarray, y: np.ndarray) -> float:
    """Pearson correlation coefficient, Eq. 19: Σ(v − v̄)(y − ȳ) / √(Σ(v − v̄)² Σ(y − ȳ)²)."""
    return float(_pearson_rows(np.asarray(v, dtype=float)[None, :], np.asarray(y, dtype=float))[0])


def monotonicity(v: np.ndarray, y: np.ndarray) -> float:
    """|#(Δv > 0) − #(Δv < 0)| / (n − 1) with the values taken in increasing label order."""
    return float(monotonicity_rows(np.asarray(v, dtype=float)[None, :], np.asarray(y, dtype=float))[0])


def monotonicity_rows(v: np.ndarray, y: np.ndarray) -> np.ndarray:
    """:func:`monotonicity` of every row of ``v`` against ``y``."""
    d = np.diff(v[:, np.argsort(y, kind="stable")], axis=1)
    return np.abs(np.sum(d > 0, axis=1) - np.sum(d < 0, axis=1)) / d.shape[1]


def rank_features(names: Sequence[str], values: np.ndarray, labels: Sequence[float],
                  negligible: Sequence[bool] | None = None) -> list[FeatureScore]:
    """Score every feature (rows of ``values``, shape (n_features, n_conditions)) and sort by |PCC|.

    ``negligible`` marks features that are zero by construction and only carry round-off (e.g. the mean of a
    zero-mean signal); they get no score, with that reason.

    Vectorised over features: Pearson by Eq. 19 on every row, Spearman as Pearson of the average ranks
    (:func:`average_ranks`, what ``scipy.stats.spearmanr`` computes). Features without a score follow the scored
    ones, in their original order. Ties keep feature order.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape[0] != len(names):
        raise InputError("values", f"expected shape ({len(names)}, n_conditions), got {values.shape}")
    y = check_labels(labels, values.shape[1])
    finite = np.all(np.isfinite(values), axis=1)
    safe = np.where(finite[:, None], values, 0.0)
    scale = np.max(np.abs(safe), axis=1)
    with np.errstate(over="ignore"):
        constant = np.ptp(safe, axis=1) <= 1e-12 * scale
    pcc = _pearson_rows(safe, y)
    rho = _pearson_rows(average_ranks(safe), average_ranks(y))
    mono = monotonicity_rows(safe, y)
    zero = np.zeros(len(names), bool) if negligible is None else np.asarray(negligible, bool)
    scores = []
    for i, n in enumerate(names):
        if zero[i]:
            scores.append(FeatureScore(n, None, None, None, reason="zero by construction (round-off only)"))
        elif not finite[i]:
            scores.append(FeatureScore(n, None, None, None, reason="not finite in some condition"))
        elif constant[i]:
            scores.append(FeatureScore(n, None, None, None, reason="constant over the conditions"))
        else:
            scores.append(FeatureScore(n, float(pcc[i]), float(rho[i]) if np.isfinite(rho[i]) else None,
                                       float(mono[i])))
    scored = sorted((s for s in scores if s.pcc is not None), key=lambda s: -abs(s.pcc))
    return scored + [s for s in scores if s.pcc is None]


def average_ranks(a: ArrayLike) -> np.ndarray:
    """1-based ranks along the last axis, ties given the mean of their ranks: ``scipy.stats.rankdata`` (method
    "average"), the ranks Spearman's ρ correlates. ``scipy.stats`` (≈ 0.5 s to import) is imported on first use,
    not with gearviz."""
    from scipy.stats import rankdata

    return np.asarray(rankdata(np.asarray(a, dtype=float), axis=-1), dtype=float)


def _unit_scale(a: np.ndarray) -> np.ndarray:
    """Rows of ``a`` divided by their largest magnitude: Eq. 19 is scale-free, and its sums of squares then
    neither overflow (values of 1e160) nor underflow (denormal labels)."""
    s = np.max(np.abs(a), axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(s > 0, a / np.where(s > 0, s, 1.0), 0.0)


def _pearson_rows(v: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Eq. 19 for every row of ``v`` against ``y``, on unit-scaled copies (scale-safe sums)."""
    v, y = _unit_scale(v), _unit_scale(y)
    dv = v - v.mean(axis=1, keepdims=True)
    dy = y - y.mean()
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return np.clip((dv @ dy) / np.sqrt(np.sum(dv * dv, axis=1) * (dy @ dy)), -1.0, 1.0)


def normalised_trend(v: np.ndarray) -> np.ndarray:
    """Eq. 20: (V − V_perfect)/(V_severe − V_perfect), first and last entries as perfect and severe.

    NaN where the feature does not change between them (nothing to normalise by).
    """
    v = np.asarray(v, dtype=float)
    span = v[..., -1:] - v[..., :1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(span != 0, (v - v[..., :1]) / span, np.nan)
