"""Detection metrics of a feature: damaged samples against healthy ones over noise seeds (docs/explore.md).

Every function takes ``damaged`` of shape ``(..., n1, F)`` and ``healthy`` of shape ``(..., n2, F)`` (seeds on the
second-to-last axis, features last) and returns ``(..., F)``:

* :func:`effect_size` — the standardised mean difference with the pooled standard deviation (Cohen's d,
  Cohen 1988): ``d = (x̄_d − x̄_h) / s_p``, ``s_p² = ((n1 − 1) s_d² + (n2 − 1) s_h²) / (n1 + n2 − 2)``, the
  sample variances with ``n − 1``;
* :func:`auc` — the area under the ROC curve of the feature as a detector, ``AUC = U / (n1 n2)`` with ``U`` the
  Mann–Whitney statistic of the damaged sample, ``#(x_d > x_h) + ½ #(x_d = x_h)`` over all pairs (what
  ``scipy.stats.mannwhitneyu(damaged, healthy).statistic`` returns; Hanley & McNeil 1982). 0.5 is chance, 1 a
  feature that rises with the damage and separates perfectly, 0 one that falls and separates perfectly;
* :func:`pod` — the probability of detection at a false-alarm rate ``α`` (default 5 %): a one-sided threshold in
  the direction of the effect (the sign of ``x̄_d − x̄_h``) set on the healthy seeds so that at most
  ``⌊α n2⌋`` of them lie beyond it, and the fraction of damaged seeds strictly beyond it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["effect_size", "auc", "pod", "threshold", "FALSE_ALARM", "POD_LEVEL"]

#: False-alarm rate of the detection threshold.
FALSE_ALARM = 0.05
#: POD a feature must reach for a pit to count as detectable (:meth:`SweepResult.smallest_detectable`).
POD_LEVEL = 0.9


def effect_size(damaged: NDArray, healthy: NDArray) -> NDArray[np.float64]:
    """Cohen's d with the pooled SD; NaN where a sample is not finite, ±inf where both samples are constant
    but differ, 0 where they are constant and equal."""
    d, h = np.asarray(damaged, float), np.asarray(healthy, float)
    n1, n2 = d.shape[-2], h.shape[-2]
    with np.errstate(all="ignore"):
        diff = d.mean(axis=-2) - h.mean(axis=-2)
        sp = np.sqrt(((n1 - 1) * d.var(axis=-2, ddof=1) + (n2 - 1) * h.var(axis=-2, ddof=1)) / (n1 + n2 - 2))
        out = np.where(sp > 0, diff / np.where(sp > 0, sp, 1.0), np.where(diff == 0, 0.0, np.sign(diff) * np.inf))
    return np.where(np.isfinite(diff) & np.isfinite(sp), out, np.nan)


def auc(damaged: NDArray, healthy: NDArray) -> NDArray[np.float64]:
    """``U / (n1 n2)``, the Mann–Whitney U of the damaged sample from average ranks (ties count ½); NaN where a
    value is NaN."""
    from scipy.stats import rankdata

    d, h = np.asarray(damaged, float), np.asarray(healthy, float)
    n1, n2 = d.shape[-2], h.shape[-2]
    both = np.concatenate([d, h], axis=-2)
    ranks = rankdata(both, axis=-2)
    u = ranks[..., :n1, :].sum(axis=-2) - n1 * (n1 + 1) / 2.0
    bad = np.any(np.isnan(both), axis=-2)
    return np.where(bad, np.nan, u / (n1 * n2))


def threshold(healthy: NDArray, upward: NDArray, alpha: float = FALSE_ALARM) -> NDArray[np.float64]:
    """The detection threshold on the healthy seeds: with ``k = ⌊α n2⌋`` and the healthy values sorted, the
    ``(k + 1)``-th largest for an upward effect, the ``(k + 1)``-th smallest for a downward one."""
    h = np.sort(np.asarray(healthy, float), axis=-2)
    n2 = h.shape[-2]
    k = min(n2 - 1, int(math.floor(alpha * n2 + 1e-9)))
    return np.where(upward, h[..., n2 - 1 - k, :], h[..., k, :])


def pod(damaged: NDArray, healthy: NDArray, alpha: float = FALSE_ALARM) -> NDArray[np.float64]:
    """Fraction of damaged seeds strictly beyond :func:`threshold`, in the direction of the effect; NaN where a
    value is not finite."""
    d, h = np.asarray(damaged, float), np.asarray(healthy, float)
    with np.errstate(all="ignore"):
        up = d.mean(axis=-2) >= h.mean(axis=-2)
        tau = threshold(h, up, alpha)[..., None, :]
        hits = np.where(up[..., None, :], d > tau, d < tau)
    out = hits.mean(axis=-2)
    bad = ~(np.all(np.isfinite(d), axis=-2) & np.all(np.isfinite(h), axis=-2))
    return np.where(bad, np.nan, out)
