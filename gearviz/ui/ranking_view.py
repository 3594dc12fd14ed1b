"""Feature ranking and robustness studies of one session (docs/model.md §7–§8): Tabulator, Fig. 9 trend, heat maps.

Two :class:`panel.viewable.Viewer` components read a :class:`~gearviz.ui.state.SessionState`:

* :class:`RankingView` — the 114 features sorted by |PCC| (Eq. 19) with Spearman, monotonicity, the spread
  of the PCC over noise seeds and a sparkline of the normalised trend (Eq. 20); a click on a row shows that
  feature's normalised trend over the health conditions (the paper's Fig. 9) and its definition (Table 3).
* :class:`StudiesView` — the damping and noise studies as two PCC heat maps (feature × setting) and the
  damping-insensitive, stable and recommended features of :mod:`gearviz.studies`.

The views compute nothing physical: every number comes from ``state.result`` (a
:class:`~gearviz.pipeline.StudyResult`) and ``state.damping`` / ``state.noise``
(:class:`~gearviz.studies.StudyTable`). The plain functions below only reshape those numbers into frames
for the widgets and are tested without a browser (``tests/ui/test_ranking_view_data.py``).

Choice recorded: with several noise seeds the per-seed trends are normalised by the *seed-mean* perfect
and severe values, ``(V_s − V̄_perfect)/(V̄_severe − V̄_perfect)``, so the error bars show the spread at
every condition (normalising each seed by its own end points would pin both ends to 0 and 1). The mean
line is exactly Eq. 20 of the seed-mean values, :func:`gearviz.ranking.normalised_trend`.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Collection, Sequence
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
import param
from bokeh.models import HoverTool
from bokeh.models.widgets.tables import NumberFormatter

from ..features import INDICATORS, Indicator, feature_index
from ..pipeline import StudyResult
from ..ranking import normalised_trend
from ..studies import StudyTable, damping_insensitive, recommended_features, stable_features
from .state import SessionState

hv.extension("bokeh", logo=False)
# Plain canvas, not WebGL (HoloViews' default), as for the other views: WebGL without a GPU (headless, VMs, many
# laptops' software GL) spends ~80 ms per plot on every repaint.
hv.renderer("bokeh").webgl = False

log = logging.getLogger("gearviz.ui")

__all__ = [
    "RankingView",
    "StudiesView",
    "SIGNAL_TYPES",
    "SIGNAL_HELP",
    "UNSTABLE_NOTE",
    "HEATMAP_FLOOR",
    "ROUNDOFF_NOTE",
    "roundoff_features",
    "signal_type",
    "indicator_of",
    "is_unstable",
    "condition_ticks",
    "sparkline_svg",
    "ranking_frame",
    "trend_frame",
    "heatmap_features",
    "study_frame",
    "study_level_labels",
    "study_lists",
]

#: Choices of the signal-type filter.
SIGNAL_TYPES: tuple[str, ...] = ("all", "RAW", "RES", "DIFF", "FSB")

#: One line per signal type (docs/model.md §6), for the definition panel.
SIGNAL_HELP: dict[str, str] = {
    "RAW": "RAW — the simulated vibration y1 with its mean removed",
    "RES": "RES — RAW without the mesh harmonics (orders 19h)",
    "DIFF": "DIFF — RES without the first-order sidebands (orders 19h ± 1)",
    "FSB": "FSB — only the first-order sidebands (RES − DIFF)",
}

#: The warning shown with F5 (docs/model.md §7).
UNSTABLE_NOTE = "⚠ harmonic mean N/Σ(1/x): unstable on zero-mean signals (a sample near 0 dominates)"

#: Lower end of the heat maps' |PCC| colour scale: the good features differ in the second decimal, so the
#: scale spans [0.9, 1] and anything weaker is drawn grey (its value is printed in the cell).
HEATMAP_FLOOR = 0.9

#: Below this fraction of the signal's RMS a feature in the signal's unit is round-off (:func:`roundoff_features`).
ROUNDOFF_REL = 1e-9
ROUNDOFF_NOTE = "⚠ ≈ 0 by construction (round-off): its PCC is meaningless"
# indicators whose value has the signal's unit (max, min, mean, p2p, harmonic/trimmed mean, std, MAD, IQR, RMS, …)
_SIGNAL_UNIT_INDICATORS = frozenset({1, 2, 3, 4, 5, 6, 8, 9, 10, 11, 21, 23})

_TABLE_COLUMNS = ["rank", "feature", "signal", "indicator", "pcc", "spread", "spearman", "monotonicity", "trend",
                  "note"]


# --------------------------------------------------------------------------------------------------
# pure data shaping (no Panel)
# --------------------------------------------------------------------------------------------------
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


def roundoff_features(result: StudyResult, rel: float = ROUNDOFF_REL) -> set[str]:
    """Features in the signal's own unit whose every value is below ``rel`` × that signal's RMS (F21).

    These are zero by construction (F3, the mean, of the four zero-mean signals): their values — and hence
    their PCC — are floating-point round-off, however high the PCC happens to be.
    """
    mean = np.abs(result.mean_features)
    out = set()
    for f in result.feature_names:
        ind = indicator_of(f)
        if ind.number not in _SIGNAL_UNIT_INDICATORS:
            continue
        rms = mean[feature_index(f"{signal_type(f)}-F21")].max()
        v = mean[feature_index(f)]
        if rms > 0 and np.all(np.isfinite(v)) and v.max() < rel * rms:
            out.add(f)
    return out


def ranking_frame(result: StudyResult) -> pd.DataFrame:
    """One row per feature in ranking order (|mean PCC| first, unscored features last).

    Columns: ``rank`` (1 … 114), ``feature``, ``signal``, ``indicator`` (``"F11 interquartile range"``),
    ``pcc`` (mean PCC over the seeds), ``spread`` (its standard deviation over the seeds, 0 with one),
    ``spearman``, ``monotonicity``, ``abs_pcc``, ``trend`` (an SVG sparkline of Eq. 20 of the seed-mean
    values) and ``note`` (why a feature is unscored, the F5 warning and :data:`ROUNDOFF_NOTE`). Missing
    scores are NaN.
    """
    mean = result.mean_features
    tiny = roundoff_features(result)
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
    return pd.DataFrame(rows, columns=[*_TABLE_COLUMNS[:8], "abs_pcc", *_TABLE_COLUMNS[8:]])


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
    """Axis labels of a study's settings: ``"0"``, ``"0.05"`` … for ζ; ``"no noise"``, ``"10 dB"`` … for SNR."""
    if study.name == "noise":
        return ["no noise" if k == "none" else f"{float(k):g} dB".replace("-", "−") for k in study.keys]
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


# --------------------------------------------------------------------------------------------------
# components
# --------------------------------------------------------------------------------------------------
_RANKING_HELP = """\
**What to look for.** Each row is one feature: an indicator of Table 3 (F1–F36) computed on one signal
(RAW, RES, DIFF, FSB). **PCC** is the Pearson correlation (Eq. 19) of its values over the health
conditions with the damage label (largest pitted-area fraction of a tooth); |PCC| near 1 means the feature
moves in step with the pitting. **Spearman** and **monotonicity** (1 = strictly monotone) tell a steady trend
from one driven by a single condition. The paper finds *dispersion* measures best — interquartile range,
standard deviation, mean and median absolute deviation, RMS — at PCC ≈ 0.97–0.98. Click a row to see its
normalised trend (Eq. 20: 0 = perfect, 1 = severe): slight pitting barely moves it, the change comes from
moderate on. With several noise seeds, **±** and the error bars show the spread over the seeds.
"""

_STUDIES_HELP = """\
**What to look for.** Would a feature still work with other damping, or in noise? Each heat map row is a
feature, each column a setting; the cell shows its PCC with the damage labels, the colour its |PCC| from
0.9 (light) to 1 (dark blue), grey below 0.9. A robust feature stays dark along its row.
**Damping-insensitive**: in the top 10 under every damping ratio ζ (noise free). **Stable**: the best
worst-case |PCC| over the SNR levels (at the scenario's ζ, mean over its noise seeds). **Recommended**: both.
As in the paper, noise reshuffles the ranking far more than damping does.
"""


class RankingView(pn.viewable.Viewer):
    """Tabulator of the 114 features ranked by |PCC|, with the trend and definition of the selected one.

    Parameters
    ----------
    state
        The session whose ``result`` is shown; the view follows every change of ``state.result`` and keeps
        the selected feature.

    Attributes
    ----------
    table : pn.widgets.Tabulator
        The ranking (one row per feature, :func:`ranking_frame`), single-row selection.
    trend : pn.pane.HoloViews
        The normalised trend of the selected feature over the conditions (Fig. 9).
    definition : pn.pane.Markdown
        Name, signal, formula and scores of the selected feature (and the F5 warning).
    """

    signal = param.Selector(default="all", objects=list(SIGNAL_TYPES), doc="Show the features of this signal type")
    feature = param.String(default="", doc="The selected feature (e.g. 'RAW-F11')")
    revision = param.Integer(default=0, precedence=-1, doc="Bumped when state.result changes (redraws the trend)")

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._frame = ranking_frame(state.result) if state.result is not None else pd.DataFrame(columns=_TABLE_COLUMNS)
        if not self.feature and len(self._frame):
            self.feature = str(self._frame.feature.iloc[0])
        self.table = pn.widgets.Tabulator(
            self._frame, show_index=False, selectable=1, disabled=True, layout="fit_data_stretch", height=430,
            sizing_mode="stretch_width", hidden_columns=self._hidden_columns(), header_filters={
                "feature": {"type": "input", "func": "like", "placeholder": "e.g. F11"},
                "indicator": {"type": "input", "func": "like", "placeholder": "name"}},
            titles={"rank": "#", "signal": "signal", "indicator": "indicator", "pcc": "PCC (mean)",
                    "spread": "± over seeds", "spearman": "Spearman", "monotonicity": "monotonicity",
                    "trend": "trend", "note": "note"},
            formatters={"pcc": NumberFormatter(format="0.000", nan_format="—"),
                        "spread": NumberFormatter(format="0.000", nan_format="—"),
                        "spearman": NumberFormatter(format="0.00", nan_format="—"),
                        "monotonicity": NumberFormatter(format="0.00", nan_format="—"),
                        "trend": {"type": "html"}},
            text_align={"rank": "right", "pcc": "right", "spread": "right", "spearman": "right",
                        "monotonicity": "right"},
            widths={"rank": 48, "feature": 100, "signal": 76, "trend": 118},
            # all 114 rows in the DOM (no virtual rendering): cheap at this size, and readable by tests
            configuration={"renderVertical": "basic", "columnDefaults": {"headerSort": True}},
            selection=[0] if len(self._frame) else [],
        )
        self.table.add_filter(pn.bind(_filter_signal, signal=self.param.signal))
        self.table.param.watch(self._on_selection, "selection")
        self._filter = pn.widgets.RadioButtonGroup.from_param(self.param.signal, label="signal type",
                                                              color="primary", variant="outline")
        self.trend = pn.pane.HoloViews(self._trend_dmap(), sizing_mode="stretch_width", height=340,
                                       name="trend", min_width=320)
        self.definition = pn.pane.Markdown(self._definition_text(), sizing_mode="stretch_width",
                                           css_classes=["gv-definition"], name="definition")
        self._count = pn.pane.Markdown(self._count_text(), margin=(0, 10))
        state.param.watch(self._on_result, "result")
        self.param.watch(self._on_feature, "feature")
        self.param.watch(lambda e: setattr(self._count, "object", self._count_text()), "signal")
        self._layout = pn.Column(
            pn.pane.Markdown(_RANKING_HELP, sizing_mode="stretch_width", styles={"font-size": "0.9em"}),
            pn.Row(pn.pane.Markdown("**Signal type:**", margin=(0, 5, 0, 10), align="center"), self._filter, self._count),
            self.table,
            pn.Row(self.trend, pn.Column(self.definition, width=380, margin=(10, 10)), sizing_mode="stretch_width"),
            sizing_mode="stretch_width", name="Feature ranking")

    # --- public -------------------------------------------------------------------------------------
    def select(self, feature: str) -> None:
        """Select ``feature`` (as a click on its row would)."""
        rows = np.flatnonzero(self._frame.feature.to_numpy() == feature)
        if not len(rows):
            raise ValueError(f"unknown feature {feature!r}")
        self.table.selection = [int(rows[0])]

    def __panel__(self) -> pn.viewable.Viewable:
        return self._layout

    # --- internals ----------------------------------------------------------------------------------
    def _hidden_columns(self) -> list[str]:
        res = self.state.result
        hidden = ["abs_pcc"]
        if res is None or res.features.shape[0] < 2:
            hidden.append("spread")
        return hidden

    def _count_text(self) -> str:
        n = len(self._frame) if self.signal == "all" else int((self._frame.signal == self.signal).sum())
        scored = int(np.isfinite(self._frame.pcc.to_numpy(dtype=float)).sum()) if len(self._frame) else 0
        seeds = self.state.result.features.shape[0] if self.state.result is not None else 0
        extra = f", PCC mean ± std over {seeds} noise seeds" if seeds > 1 else ""
        return f"{n} features shown ({scored} of {len(self._frame)} scored{extra})"

    def _on_selection(self, event: param.parameterized.Event) -> None:
        if event.new:
            self.feature = str(self._frame.feature.iloc[event.new[0]])

    def _on_feature(self, event: param.parameterized.Event) -> None:
        self._refresh_detail()

    def _on_result(self, event: param.parameterized.Event) -> None:
        if event.new is None:
            return
        try:
            frame = ranking_frame(event.new)
        except Exception:  # noqa: BLE001 - never a traceback into the page
            log.exception("ranking view: could not build the table")
            return
        keep = self.feature if self.feature in set(frame.feature) else str(frame.feature.iloc[0])
        self._frame = frame
        idx = int(np.flatnonzero(frame.feature.to_numpy() == keep)[0])
        with param.parameterized.discard_events(self):
            self.feature = keep
        self.table.param.update(value=frame, hidden_columns=self._hidden_columns(), selection=[idx])
        self._count.object = self._count_text()
        self.revision += 1  # redraws the trend
        self._refresh_detail()

    def _refresh_detail(self) -> None:
        self.definition.object = self._definition_text()

    def _score(self, feature: str) -> Any:
        res = self.state.result
        return None if res is None else next((r for r in res.ranking if r.feature == feature), None)

    def trend_title(self) -> str:
        """Title of the trend plot of the selected feature (name, indicator and PCC)."""
        res, feat = self.state.result, self.feature
        if res is None or not feat:
            return "no result yet"
        sc = self._score(feat)
        pcc = "no score" if sc is None or sc.pcc_mean is None else (
            f"PCC {sc.pcc_mean:+.3f}" + (f" ± {sc.pcc_std:.3f} over {res.features.shape[0]} seeds"
                                         if res.features.shape[0] > 1 else ""))
        return f"{feat} ({indicator_of(feat).name}): normalised trend, {pcc}"

    def _trend_dmap(self) -> hv.DynamicMap:
        # One DynamicMap updated in place (new data, title and ranges) instead of a new Bokeh figure per
        # selection, several times faster (docs/notes.md). The layers are the same for every frame.
        stream = hv.streams.Params(self, ["feature", "revision"])
        return hv.DynamicMap(lambda feature, revision: self._trend_overlay(), streams=[stream]).opts(
            hv.opts.Overlay(legend_position="top_left", responsive=True, height=340, show_grid=True,
                            fontsize={"title": "10.5pt"}, framewise=True),
            hv.opts.Curve(tools=["hover"], framewise=True), hv.opts.Scatter(tools=["hover"], framewise=True),
            hv.opts.ErrorBars(framewise=True))

    def _trend_overlay(self) -> hv.Overlay:
        res, feat = self.state.result, self.feature
        if res is not None and feat:
            m, seeds = trend_frame(res, feat)
            m = m.assign(err=m.spread)
        else:
            m = pd.DataFrame(columns=["condition", "normalised", "value", "spread", "err", "label_normalised",
                                      "label"], dtype=float)
            seeds = pd.DataFrame(columns=["condition", "normalised", "seed", "value"], dtype=float)
        kd = hv.Dimension("condition", label="health condition (damage label)")
        vd = hv.Dimension("normalised", label="normalised value (Eq. 20)")
        hover = [("condition", "@condition"), ("normalised", "@normalised{0.000}"), ("feature value", "@value{0.0000g}"),
                 ("± over seeds", "@spread{0.000}")]
        ref_df = m[["condition", "label_normalised", "label"]].rename(columns={"label_normalised": "normalised"})
        ref = hv.Curve(ref_df, kd, [vd, "label"], label="damage label (normalised)").opts(
            color="#888", line_dash="dashed", line_width=1.5,
            hover_tooltips=[("condition", "@condition"), ("damage label", "@label{0.000}")])
        per = hv.Scatter(seeds, kd, [vd, "seed", "value"]).opts(
            color="#1f77b4", alpha=0.3, size=5, show_legend=False,
            hover_tooltips=[("seed", "@seed"), ("normalised", "@normalised{0.000}")])
        err = hv.ErrorBars(m if len(seeds) > len(m) else m.iloc[:0], kd, [vd, "err"]).opts(  # none with one seed
            color="#1f77b4", line_width=1.5, show_legend=False)
        line = hv.Curve(m, kd, [vd, "value", "spread"], label="selected feature").opts(
            color="#1f77b4", line_width=2.5, hover_tooltips=hover)
        pts = hv.Scatter(m, kd, [vd, "value", "spread"]).opts(color="#1f77b4", size=9, hover_tooltips=hover)
        return hv.Overlay([ref, per, err, line, pts]).opts(title=self.trend_title())

    def _definition_text(self) -> str:
        feat = self.feature
        if not feat:
            return "Select a feature in the table."
        ind, sig = indicator_of(feat), signal_type(feat)
        sc = self._score(feat)
        lines = [f"### {feat}", f"**{ind.key} — {ind.name}** on {SIGNAL_HELP[sig]}.", "",
                 f"Definition: `{ind.formula}`", ""]
        if sc is not None and sc.pcc_mean is not None:
            lines.append(f"PCC **{sc.pcc_mean:+.3f}**" + (f" ± {sc.pcc_std:.3f} (seeds)" if sc.pcc_std else "")
                         + f", Spearman {sc.spearman:+.2f}" * (sc.spearman is not None)
                         + f", monotonicity {sc.monotonicity:.2f}" * (sc.monotonicity is not None))
        elif sc is not None:
            lines.append(f"No score: {sc.reason}.")
        if is_unstable(feat):
            lines += ["", f"**{UNSTABLE_NOTE}.** All four signals have (near) zero mean — RAW has its mean "
                          "removed — so it can be huge, flip sign or be infinite from one record to the next: "
                          "do not trust its rank."]
        notes = self._frame.loc[self._frame.feature == feat, "note"]
        if len(notes) and ROUNDOFF_NOTE in notes.iloc[0]:
            lines += ["", f"**{ROUNDOFF_NOTE}.** The signal has zero mean by construction, so what is left is "
                          "floating-point noise ~1e-18 of the RMS; a high |PCC| here is chance."]
        lines += ["", "The dashed line is the damage label normalised the same way: a perfect feature follows it."]
        return "\n".join(lines)


def _filter_signal(df: pd.DataFrame, signal: str = "all") -> pd.DataFrame:
    return df if signal == "all" or not len(df) else df[df["signal"] == signal]


class StudiesView(pn.viewable.Viewer):
    """The damping and noise studies of the session's scenario: two PCC heat maps and the feature lists.

    The studies (8 scenario evaluations, ~2 s cold, cached afterwards) run on a worker thread when the
    button is pressed; once run, the view recomputes them after every scenario change while ``follow`` is
    on (``state.submit`` resets ``state.damping``/``state.noise`` to None).

    Parameters
    ----------
    state
        The session; its ``run_studies`` computes ``damping`` and ``noise``.

    Attributes
    ----------
    button : pn.widgets.Button
        "Run studies".
    damping_plot, noise_plot : pn.pane.HoloViews
        PCC of the heat-map features (:func:`heatmap_features`) over ζ and over SNR.
    lists : pn.pane.Markdown
        Damping-insensitive, stable (with worst |PCC|) and recommended features.
    """

    top = param.Integer(default=15, bounds=(1, 114), doc="Heat-map rows: the top features of the current ranking")
    follow = param.Boolean(default=True, doc="Recompute the studies after each scenario change once they were run")
    running = param.Boolean(default=False, doc="True while the studies are being computed")

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._requested = False
        self._lock = threading.Lock()
        self.button = pn.widgets.Button(label="Run studies", color="primary", icon="player-play", width=160)
        self.button.on_click(self._on_click)
        self._spinner = pn.indicators.LoadingSpinner(value=False, size=28, margin=(8, 10), visible=False)
        self._status = pn.pane.Markdown("", margin=(8, 10))
        self._follow = pn.widgets.Checkbox.from_param(self.param.follow, label="recompute on every scenario change",
                                                      margin=(14, 10))
        self.damping_plot = pn.pane.HoloViews(self._placeholder("damping"), sizing_mode="stretch_width",
                                              min_height=360, name="damping heat map")
        self.noise_plot = pn.pane.HoloViews(self._placeholder("noise"), sizing_mode="stretch_width",
                                            min_height=360, name="noise heat map")
        self.lists = pn.pane.Markdown("", sizing_mode="stretch_width", name="study lists")
        self._stable = pn.pane.Markdown("", sizing_mode="stretch_width", name="stable features")
        state.param.watch(self._on_studies, ["damping", "noise"])
        self.param.watch(lambda e: self._refresh(), "top")
        self.param.watch(self._on_running, "running")
        self._layout = pn.Column(
            pn.pane.Markdown(_STUDIES_HELP, sizing_mode="stretch_width", styles={"font-size": "0.9em"}),
            pn.Row(self.button, self._spinner, self._follow, self._status),
            pn.Row(self.damping_plot, self.noise_plot, sizing_mode="stretch_width"),
            pn.Row(self.lists, self._stable, sizing_mode="stretch_width"), sizing_mode="stretch_width", name="Studies")
        self._refresh()

    # --- public -------------------------------------------------------------------------------------
    def run(self, wait: bool = False) -> None:
        """Compute the studies of the current scenario (on a worker thread in a server session).

        Parameters
        ----------
        wait
            Run in the calling thread and return when done (the default outside a server session).
        """
        self._requested = True
        if self.state.damping is not None and self.state.noise is not None:
            self._refresh()
            return
        with self._lock:
            if self.running:
                return
            self.running = True
        if wait:
            self._work(None)
        else:  # in the session's study pool (off the loop, cancelled with the scenario or the session)
            self.state.start_studies(done=lambda ok: self._finish())

    def __panel__(self) -> pn.viewable.Viewable:
        return self._layout

    # --- internals ----------------------------------------------------------------------------------
    def _on_click(self, event: param.parameterized.Event) -> None:
        self.run()

    def _work(self, doc: Any) -> None:
        try:
            for _ in range(5):  # the scenario may change while we compute: then compute again
                scenario = self.state.scenario
                self.state.run_studies()
                if self.state.scenario is scenario:
                    break
                with param.parameterized.batch_call_watchers(self.state):
                    self.state.damping, self.state.noise = None, None
        except Exception:  # noqa: BLE001
            log.exception("studies view: run failed")
        finally:
            if doc is None:
                self._finish()
            else:
                doc.add_next_tick_callback(self._finish)

    def _finish(self) -> None:
        self.running = False
        self._refresh()

    def _on_running(self, event: param.parameterized.Event) -> None:
        self._spinner.value = self._spinner.visible = event.new
        self.button.disabled = event.new
        self.damping_plot.loading = self.noise_plot.loading = event.new
        if event.new:
            self._status.object = "computing the damping study (4 ζ) and the noise study (4 SNR levels × seeds)…"

    def _on_studies(self, *events: param.parameterized.Event) -> None:
        if self.running:
            return  # the worker refreshes when it is done
        stale = self.state.damping is None or self.state.noise is None
        if stale and self._requested and self.follow:
            self.run()
        else:
            self._refresh()

    def _placeholder(self, which: str) -> hv.Text:
        title = "PCC over damping ratios" if which == "damping" else "PCC over SNR levels"
        return hv.Text(0.5, 0.5, "press “Run studies”").opts(
            title=title, xaxis=None, yaxis=None, responsive=True, height=360, text_color="#888", toolbar=None)

    def _refresh(self) -> None:
        d, n, res = self.state.damping, self.state.noise, self.state.result
        if d is None or n is None or res is None:
            self.damping_plot.object = self._placeholder("damping")
            self.noise_plot.object = self._placeholder("noise")
            self.lists.object = self._stable.object = ""
            if not self.running:
                self._status.object = ("studies out of date: press “Run studies”" if self._requested
                                       else "not computed yet (~2 s)")
            return
        try:
            feats = heatmap_features(res, d, n, self.top)
            flagged = {f for f in feats if is_unstable(f)} | roundoff_features(res)
            self.damping_plot.object = self._heatmap(d, feats, "damping ratio ζ", "PCC over damping ratios (no noise)",
                                                     flagged)
            seeds = res.scenario.seeds
            self.noise_plot.object = self._heatmap(
                n, feats, "SNR", f"PCC over SNR levels (ζ = {res.scenario.zeta:g}, {seeds} seed{'s' * (seeds != 1)})",
                flagged)
            self.lists.object, self._stable.object = self._lists_text(d, n)
            self._status.object = f"studies of the current scenario ({len(feats)} features shown)"
        except Exception:  # noqa: BLE001
            log.exception("studies view: refresh failed")
            self._status.object = "could not draw the studies (see the server log)"

    @staticmethod
    def _heatmap(study: StudyTable, features: Sequence[str], xlabel: str, title: str,
                 flagged: Collection[str] = ()) -> hv.Overlay:
        df = study_frame(study, features, flagged=flagged)
        x = hv.Dimension("level", label=xlabel, values=study_level_labels(study))
        y = hv.Dimension("row", label="feature (⚠: see the ranking's note)" if flagged else "feature",
                         values=list(dict.fromkeys(df.row))[::-1])
        hover = HoverTool(tooltips=[("feature", "@row"), (xlabel, "@level"), ("PCC", "@pcc{0.000}"),
                                    ("± over seeds", "@spread{0.000}")])
        hm = hv.HeatMap(df, [x, y], [hv.Dimension("abs_pcc", label="|PCC|"), "pcc", "spread"]).opts(
            cmap="Blues", clim=(HEATMAP_FLOOR, 1.0), clipping_colors={"min": "#d9d9d9", "NaN": "#ffffff"},
            colorbar=True, tools=[hover], responsive=True, min_height=360, height=max(360, 22 * len(features) + 110),
            title=title, colorbar_opts={"title": "|PCC|"}, line_color="white", line_width=1)
        labels = hv.Labels(df, [x, y], ["text", "text_color"]).opts(text_font_size="8pt", text_color="text_color")
        return (hm * labels).opts(responsive=True)

    @staticmethod
    def _lists_text(damping: StudyTable, noise: StudyTable, top: int = 10) -> tuple[str, str]:
        lists = study_lists(damping, noise, top)
        ins = ", ".join(f"`{f}`" for f in lists["insensitive"]) or "none"
        rec = ", ".join(f"**`{f}`**" for f in lists["recommended"]) or "none"
        stable = "\n".join(f"| {i} | `{r['feature']}` | {indicator_of(r['feature']).name} | {r['worst_abs_pcc']:.3f} |"
                           for i, r in enumerate(lists["stable"], 1))
        return (f"#### Recommended (damping-insensitive and stable)\n{rec}\n\n"
                f"#### Damping-insensitive (top {top} at every ζ)\n{ins}\n",
                f"#### Stable (top {top} by the worst |PCC| over the SNR levels)\n\n"
                f"| # | feature | indicator | worst \\|PCC\\| |\n|---:|---|---|---:|\n{stable}\n")

