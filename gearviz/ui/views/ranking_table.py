"""The numbers of the ranking and studies views, shaped for their widgets (no Panel, no HoloViews).

Every number comes from a :class:`~gearviz.pipeline.StudyResult` (the ranking, the features, the round-off
features of ``StudyResult.negligible``) or a :class:`~gearviz.studies.StudyTable`; these functions only reshape
them into frames and are tested without a browser (``tests/ui/test_ranking_view_data.py``).
:mod:`gearviz.ui.views.ranking_view` and :mod:`gearviz.ui.views.studies_view` draw them.

Choice recorded: with several noise seeds the per-seed trends are normalised by the *seed-mean* perfect
and severe values, ``(V_s − V̄_perfect)/(V̄_severe − V̄_perfect)``, so the error bars show the spread at
every condition (normalising each seed by its own end points would pin both ends to 0 and 1). The mean
line is exactly Eq. 20 of the seed-mean values, :func:`gearviz.ranking.normalised_trend`.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

import numpy as np
import pandas as pd

from ...features import INDICATORS, Indicator, feature_index
from ...pipeline import StudyResult
from ...ranking import normalised_trend
from ...signals import SIGNAL_KEYS, SIGNAL_LABELS
from ...studies import StudyTable, damping_insensitive, recommended_features, stable_features

__all__ = [
    "SIGNAL_TYPES",
    "SIGNAL_HELP",
    "UNSTABLE_NOTE",
    "HEATMAP_FLOOR",
    "ROUNDOFF_NOTE",
    "TABLE_COLUMNS",
    "signal_type",
    "indicator_of",
    "is_unstable",
    "condition_ticks",
    "sparkline_svg",
    "ranking_frame",
    "filter_signal",
    "trend_frame",
    "heatmap_features",
    "study_frame",
    "study_level_labels",
    "study_lists",
]

#: Choices of the signal-type filter: all, then the signals' labels (RAW, RES, DIFF, FSB).
SIGNAL_TYPES: tuple[str, ...] = ("all", *(SIGNAL_LABELS[k] for k in SIGNAL_KEYS))

_SIGNAL_TEXT: dict[str, str] = {
    "raw": "the simulated vibration y1 with its mean removed",
    "res": "RAW without the mesh harmonics (orders 19h)",
    "diff": "RES without the first-order sidebands (orders 19h ± 1)",
    "fsb": "only the first-order sidebands (RES − DIFF)",
}
#: One line per signal type (docs/model.md §6), for the definition panel, keyed by the signal's label.
SIGNAL_HELP: dict[str, str] = {SIGNAL_LABELS[k]: f"{SIGNAL_LABELS[k]} — {_SIGNAL_TEXT[k]}" for k in SIGNAL_KEYS}

#: The warning shown with F5 (docs/model.md §7).
UNSTABLE_NOTE = "⚠ harmonic mean N/Σ(1/x): unstable on zero-mean signals (a sample near 0 dominates)"

#: Lower end of the heat maps' |PCC| colour scale: the good features differ in the second decimal, so the
#: scale spans [0.9, 1] and anything weaker is drawn grey (its value is printed in the cell).
HEATMAP_FLOOR = 0.9

#: The note of the features the pipeline finds zero by construction (``StudyResult.negligible``: their values are
#: round-off, and they are left unscored).
ROUNDOFF_NOTE = "⚠ ≈ 0 by construction (round-off): left unscored"

#: Columns of the ranking table (:func:`ranking_frame` adds ``abs_pcc`` before ``trend``).
TABLE_COLUMNS = ["rank", "feature", "signal", "indicator", "pcc", "spread", "spearman", "monotonicity", "trend",
                 "note"]


def signal_type(feature: str) -> str:
    """Signal label of a feature name: ``"RAW-F11"`` → ``"RAW"``."""
    feature_index(feature)  # InputError for an unknown name
    return feature.split("-", 1)[0]


def indicator_of(feature: str) -> Indicator:
    """The Table 3 indicator behind a feature: ``"FSB-F6"`` → F6, trimmed mean."""
    feature_index(feature)
    return INDICATORS[int(feature.rsplit("-F", 1)[1]) - 1]


def is_unstable(feature: str) -> bool:
    """True for F5 (harmonic mean), literal and unstable on zero-mean signals (docs/model.md §7)."""
    return indicator_of(feature).number == 5


def condition_ticks(result: StudyResult) -> list[str]:
    """Categorical x labels of the conditions, ``"slight (0.146)"``: name and damage label, made unique."""
    out: list[str] = []
    for cond, lab in zip(result.scenario.conditions, result.labels, strict=True):
        tick = f"{cond.name} ({lab:.3g})"
        while tick in out:  # two conditions of the same name and label must not merge on a categorical axis
            tick += "′"
        out.append(tick)
    return out


def sparkline_svg(trend: Sequence[float], width: int = 84, height: int = 20, color: str = "#1f77b4") -> str:
    """A tiny inline SVG of a normalised trend (for Tabulator's ``html`` formatter); ``"—"`` if not finite.

    The vertical range is [0, 1] widened to the data, with the 0 and 1 levels drawn faintly, so a trend
    that overshoots the severe value is visible as such.
    """
    v = np.asarray(trend, dtype=float)
    if v.size < 2 or not np.all(np.isfinite(v)):
        return '<span title="no normalised trend (the feature does not change from perfect to severe)">—</span>'
    lo, hi = min(0.0, float(v.min())), max(1.0, float(v.max()))
    pad = 3.0
    xs = pad + np.arange(v.size) * (width - 2 * pad) / (v.size - 1)

    def y(val: float) -> float:
        return height - pad - (val - lo) / (hi - lo) * (height - 2 * pad)

    pts = " ".join(f"{x:.1f},{y(val):.1f}" for x, val in zip(xs, v, strict=True))
    dots = "".join(f'<circle cx="{x:.1f}" cy="{y(val):.1f}" r="1.8" fill="{color}"/>' for x, val in zip(xs, v, strict=True))
    title = "normalised trend: " + ", ".join(f"{val:.2f}" for val in v)
    return (f'<svg width="{width}" height="{height}" viewBox="0 0 {width} {height}" role="img">'
            f"<title>{title}</title>"
            f'<line x1="{pad}" x2="{width - pad}" y1="{y(0.0):.1f}" y2="{y(0.0):.1f}" stroke="#ccc" stroke-width="0.6"/>'
            f'<line x1="{pad}" x2="{width - pad}" y1="{y(1.0):.1f}" y2="{y(1.0):.1f}" stroke="#ccc" stroke-width="0.6" '
            f'stroke-dasharray="2,2"/>'
            f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="1.4"/>{dots}</svg>')


def ranking_frame(result: StudyResult) -> pd.DataFrame:
    """One row per feature in ranking order (|mean PCC| first, unscored features last).

    Columns: ``rank`` (1 … 114), ``feature``, ``signal``, ``indicator`` (``"F11 interquartile range"``),
    ``pcc`` (mean PCC over the seeds), ``spread`` (its standard deviation over the seeds, 0 with one),
    ``spearman``, ``monotonicity``, ``abs_pcc``, ``trend`` (an SVG sparkline of Eq. 20 of the seed-mean
    values) and ``note`` (why a feature is unscored, the F5 warning and :data:`ROUNDOFF_NOTE`). Missing
    scores are NaN.
    """
    mean = result.mean_features
    tiny = result.negligible
    rows = []
    for rank, fs in enumerate(result.ranking, start=1):
        ind = indicator_of(fs.feature)
        notes = [fs.reason] if fs.reason else []
        if ind.number == 5:
            notes.append("⚠ unstable on zero-mean signals")
        if fs.feature in tiny:
            notes.append(ROUNDOFF_NOTE)
        trend = normalised_trend(mean[feature_index(fs.feature)])
        rows.append({
            "rank": rank,
            "feature": fs.feature,
            "signal": signal_type(fs.feature),
            "indicator": f"{ind.key} {ind.name}" + (" ⚠" if ind.number == 5 or fs.feature in tiny else ""),
            "pcc": _num(fs.pcc_mean),
            "spread": _num(fs.pcc_std),
            "spearman": _num(fs.spearman),
            "monotonicity": _num(fs.monotonicity),
            "abs_pcc": abs(_num(fs.pcc_mean)),
            "trend": sparkline_svg(trend, color="#1f77b4" if (fs.pcc_mean or 0.0) >= 0 else "#d62728"),
            "note": "; ".join(notes),
        })
    return pd.DataFrame(rows, columns=[*TABLE_COLUMNS[:8], "abs_pcc", *TABLE_COLUMNS[8:]])


def _num(v: float | None) -> float:
    return float("nan") if v is None else float(v)


def trend_frame(result: StudyResult, feature: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The data of the Fig. 9 trend of ``feature``.

    Returns
    -------
    mean : DataFrame
        One row per condition: ``condition`` (tick label), ``name``, ``label`` (damage label), ``value``
        (seed-mean feature value), ``normalised`` (Eq. 20 of the seed-mean values), ``spread`` (standard
        deviation over the seeds of the per-seed values normalised by the seed-mean end points; 0 with one
        seed), ``lo``/``hi`` (normalised ∓ spread) and ``label_normalised`` (Eq. 20 of the labels, the
        reference a perfect feature would follow).
    seeds : DataFrame
        One row per seed and condition: ``seed``, ``condition``, ``normalised``, ``value``.
    """
    i = feature_index(feature)
    vals = result.features[:, i, :]                     # (n_seeds, n_cond)
    mean = vals.mean(axis=0)
    norm = normalised_trend(mean)
    span = mean[-1] - mean[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        per_seed = (vals - mean[0]) / span if span != 0 else np.full_like(vals, np.nan)
    spread = per_seed.std(axis=0) if vals.shape[0] > 1 else np.zeros(vals.shape[1])
    ticks = condition_ticks(result)
    names = [c.name for c in result.scenario.conditions]
    lab_norm = normalised_trend(np.asarray(result.labels, dtype=float))
    m = pd.DataFrame({"condition": ticks, "name": names, "label": np.asarray(result.labels, dtype=float),
                      "value": mean, "normalised": norm, "spread": spread, "lo": norm - spread, "hi": norm + spread,
                      "label_normalised": lab_norm})
    seed_ids = [s if s is not None else 0 for s in result.scenario.noise_seeds()]
    s = pd.DataFrame({"seed": np.repeat(seed_ids[: vals.shape[0]], vals.shape[1]),
                      "condition": ticks * vals.shape[0], "normalised": per_seed.ravel(), "value": vals.ravel()})
    return m, s


def heatmap_features(result: StudyResult, damping: StudyTable | None = None, noise: StudyTable | None = None,
                     top: int = 15) -> list[str]:
    """Rows of the study heat maps: the ``top`` scored features of the current ranking ∪ the recommended ones."""
    feats = [r.feature for r in result.ranking if r.pcc is not None][:top]
    if damping is not None and noise is not None:
        feats += [f for f in recommended_features(damping, noise) if f not in feats]
    return feats


def study_level_labels(study: StudyTable) -> list[str]:
    """Axis labels of a study's settings: ``"0"``, ``"0.05"`` … for ζ; ``"none"`` (the sidebar's word), ``"10 dB"`` … for SNR."""
    if study.name == "noise":
        return ["none" if k == "none" else f"{float(k):g} dB".replace("-", "−") for k in study.keys]
    return [f"{float(k):g}" for k in study.keys]


def study_frame(study: StudyTable, features: Sequence[str], floor: float = HEATMAP_FLOOR,
                flagged: Collection[str] = ()) -> pd.DataFrame:
    """Long-form PCC table of ``features`` over a study's settings, for :class:`holoviews.HeatMap`.

    Columns: ``level`` (axis label, :func:`study_level_labels`), ``key`` (the study key), ``feature``,
    ``row`` (its axis label: the name, with " ⚠" for the ``flagged`` ones),
    ``pcc`` (mean PCC, NaN when unscored), ``abs_pcc``, ``spread`` (its standard deviation over the seeds),
    ``text`` (the signed value printed in the cell) and ``text_color`` (white on the dark cells of a colour
    scale of |PCC| from ``floor`` to 1).
    """
    labels = study_level_labels(study)
    rows = []
    for key, lab, rk in zip(study.keys, labels, study.rankings, strict=True):
        by_name = {r.feature: r for r in rk}
        for f in features:
            r = by_name.get(f)
            pcc = _num(None if r is None else r.pcc_mean)
            rows.append({"level": lab, "key": key, "feature": f, "row": f + " ⚠" * (f in flagged),
                         "pcc": pcc, "abs_pcc": abs(pcc),
                         "spread": _num(None if r is None else r.pcc_std),
                         "text": "—" if math.isnan(pcc) else f"{pcc:.2f}".replace("-", "−"),
                         "text_color": "white" if abs(pcc) >= floor + 0.55 * (1 - floor) else "black"})
    return pd.DataFrame(rows, columns=["level", "key", "feature", "row", "pcc", "abs_pcc", "spread", "text",
                                       "text_color"])


def study_lists(damping: StudyTable, noise: StudyTable, top: int = 10) -> dict[str, list]:
    """The three lists of docs/model.md §8: ``insensitive`` (names), ``stable`` (rows with ``worst_abs_pcc``), ``recommended``."""
    return {"insensitive": damping_insensitive(damping, top), "stable": stable_features(noise, top),
            "recommended": recommended_features(damping, noise, top)}


def filter_signal(df: pd.DataFrame, signal: str = "all") -> pd.DataFrame:
    """The rows of ``df`` (a :func:`ranking_frame`) of one signal type (:data:`SIGNAL_TYPES`; "all": every row)."""
    return df if signal == "all" or not len(df) else df[df["signal"] == signal]
