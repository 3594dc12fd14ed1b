"""Prognostic suitability of features over an ensemble of run-to-failure members (docs/explore.md).

A *member* is one trajectory of every feature along a propagation, in lifetime order: one simulated propagation
seen through one noise seed or one damping value, or one measured run to failure. The three metrics are those of
Coble & Hines (2009, "Identifying optimal prognostic parameters from data: a genetic algorithms approach", PHM
Society) as MATLAB's Predictive Maintenance Toolbox computes them (``monotonicity`` with its default sign method,
``trendability``, ``prognosability``). Each lies in [0, 1], 1 being best:

* **monotonicity** ``(1/m) Σ_j |#(Δx_j > 0) − #(Δx_j < 0)| / (n_j − 1)``, the mean over the ``m`` members of each
  member's monotonicity (:func:`gearviz.ranking.monotonicity`);
* **trendability** ``min_{j,k} |corr(x_j, x_k)|``, the weakest Pearson correlation between two members'
  trajectories; members of different lengths are first resampled, linearly over the normalised lifetime
  ``[0, 1]``, to the longest member's length. A member without variation correlates with nothing (0), and a
  single member is perfectly trendable with itself (1);
* **prognosability** ``exp(−std_j(x_j(N_j)) / mean_j |x_j(N_j) − x_j(1)|)``, how tightly the members end
  relative to how far they travel (``std`` with the ``m − 1`` normalisation, 0 for a single member); a feature
  whose members do not move at all scores 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .ranking import monotonicity_rows

__all__ = ["check_members", "ensemble_monotonicity", "trendability", "prognosability", "prognostic_metrics"]


def check_members(members: Sequence[ArrayLike], field: str = "members") -> list[NDArray[np.float64]]:
    """Members as 2-D float arrays ``(n_features, n_points)`` (a 1-D member is one feature), at least two points
    each, the same feature count in all, every value finite; else :class:`InputError` naming ``field``."""
    if isinstance(members, (str, bytes)) or not hasattr(members, "__len__") or len(members) == 0:
        raise InputError(field, "must be a non-empty sequence of trajectories (one per member)")
    out = []
    for j, x in enumerate(members):
        try:
            a = np.asarray(x, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise InputError(f"{field}[{j}]", "must be an array of numbers") from None
        a = a[None, :] if a.ndim == 1 else a
        if a.ndim != 2 or a.shape[1] < 2:
            raise InputError(f"{field}[{j}]", f"must hold at least 2 points per feature, got shape {np.shape(x)}")
        if out and a.shape[0] != out[0].shape[0]:
            raise InputError(f"{field}[{j}]", f"has {a.shape[0]} features, member 0 has {out[0].shape[0]}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{field}[{j}]", "holds a value that is not finite")
        out.append(a)
    return out


def ensemble_monotonicity(members: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """Monotonicity of each feature, the mean over the members of ``|#(Δx > 0) − #(Δx < 0)| / (n − 1)``."""
    ms = check_members(members)
    return np.mean([monotonicity_rows(a, np.arange(a.shape[1], dtype=float)) for a in ms], axis=0)


def _common_length(ms: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Members resampled linearly over the normalised lifetime to the longest length: (m, n_features, n)."""
    n = max(a.shape[1] for a in ms)
    grid = np.linspace(0.0, 1.0, n)
    return np.stack([a if a.shape[1] == n else
                     np.stack([np.interp(grid, np.linspace(0.0, 1.0, a.shape[1]), row) for row in a]) for a in ms])


def trendability(members: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """Trendability of each feature: the smallest ``|corr(x_j, x_k)|`` over pairs of members."""
    x = _common_length(check_members(members))                         # (m, f, n)
    m = x.shape[0]
    if m == 1:
        return np.ones(x.shape[1])
    d = x - x.mean(axis=2, keepdims=True)
    norm = np.sqrt(np.sum(d * d, axis=2))                              # (m, f)
    flat = norm <= 1e-12 * np.max(np.abs(x), axis=2, initial=0.0) * np.sqrt(x.shape[2])
    u = np.divide(d, norm[..., None], out=np.zeros_like(d), where=~flat[..., None])
    corr = np.abs(np.einsum("jfn,kfn->fjk", u, u))                     # (f, m, m); flat members give 0
    off = ~np.eye(m, dtype=bool)
    return np.min(corr[:, off], axis=1)


def prognosability(members: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """Prognosability of each feature: ``exp(−std(final values) / mean |final − initial|)``."""
    ms = check_members(members)
    first = np.stack([a[:, 0] for a in ms])                            # (m, f)
    last = np.stack([a[:, -1] for a in ms])
    spread = last.std(axis=0, ddof=1) if len(ms) > 1 else np.zeros(last.shape[1])
    travel = np.mean(np.abs(last - first), axis=0)
    out = np.zeros_like(travel)
    moving = travel > 0
    out[moving] = np.exp(-spread[moving] / travel[moving])
    return out


def prognostic_metrics(members: Sequence[ArrayLike]) -> dict[str, NDArray[np.float64]]:
    """The three metrics of each feature: ``{"monotonicity": …, "trendability": …, "prognosability": …}``."""
    return {"monotonicity": ensemble_monotonicity(members), "trendability": trendability(members),
            "prognosability": prognosability(members)}
