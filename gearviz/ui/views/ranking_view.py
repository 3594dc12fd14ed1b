"""Feature ranking of one session (docs/model.md §7): a Tabulator of the 114 features and the Fig. 9 trend.

:class:`RankingView` reads a :class:`~gearviz.ui.session.state.SessionState`: the features sorted by |PCC| (Eq. 19) with
Spearman, monotonicity, the spread of the PCC over noise seeds and a sparkline of the normalised trend (Eq. 20);
a click on a row shows that feature's normalised trend over the health conditions (the paper's Fig. 9) and its
definition (Table 3). It computes nothing physical: the table's rows are :func:`~gearviz.ui.views.ranking_table.ranking_frame`
of ``state.result``. The studies are :mod:`gearviz.ui.views.studies_view`.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
import pandas as pd
import panel as pn
import param
from bokeh.models.widgets.tables import NumberFormatter

from ...features import FEATURE_NAMES
from ..session.state import SessionState
from ..session.text import md
from ._holoviews import hv
from .measured_overlay import MEASURED, MEASURED_COLOR, comparable, estimate, scale_free
from .ranking_table import (
    ROUNDOFF_NOTE,
    SIGNAL_HELP,
    SIGNAL_TYPES,
    TABLE_COLUMNS,
    UNSTABLE_NOTE,
    filter_signal,
    indicator_of,
    is_unstable,
    ranking_frame,
    signal_type,
    trend_frame,
)

log = logging.getLogger("gearviz.ui")

__all__ = ["RankingView"]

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


def _measured_entry(plot: Any, element: Any) -> None:
    """The trend's legend entry "measured" only when the record's line has points (the layer is always there, so
    the DynamicMap updates in place, but without a record its entry would name nothing)."""
    curve = next((e for e in element if isinstance(e, hv.Curve) and e.label == MEASURED), None)
    on = curve is not None and len(curve) > 0
    for legend in plot.state.legend:
        for item in legend.items:
            label = item.label
            text = label.get("value") if isinstance(label, dict) else getattr(label, "value", label)
            if text == MEASURED and item.visible != on:
                item.visible = on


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
        The ranking (one row per feature, :func:`~gearviz.ui.views.ranking_table.ranking_frame`), single-row selection.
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
        self._frame = ranking_frame(state.result) if state.result is not None else pd.DataFrame(columns=TABLE_COLUMNS)
        if not self.feature and len(self._frame):
            self.feature = str(self._frame.feature.iloc[0])
        self.table = pn.widgets.Tabulator(
            self._frame, show_index=False, selectable=1, disabled=True, layout="fit_data_stretch", height=300,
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
            # columns that do not fit the width (a narrow screen) are hidden from the right, not cut
            configuration={"renderVertical": "basic", "columnDefaults": {"headerSort": True}, "responsiveLayout": "hide"},
            selection=[0] if len(self._frame) else [],
        )
        self.table.add_filter(pn.bind(filter_signal, signal=self.param.signal))
        self.table.param.watch(self._on_selection, "selection")
        self._filter = pn.widgets.RadioButtonGroup.from_param(self.param.signal, label="signal type",
                                                              color="primary", variant="outline", width=300)
        # the table's 300 px (about seven rows) and the trend's 320 px: both on a 900 × 800 screen below the buttons
        self.trend = pn.pane.HoloViews(self._trend_dmap(), sizing_mode="stretch_width", height=320,
                                       name="trend", min_width=320)
        self.definition = pn.pane.Markdown(self._definition_text(), sizing_mode="stretch_width",
                                           css_classes=["gv-definition"], name="definition")
        self._count = pn.pane.Markdown(self._count_text(), margin=(0, 10), width=300)
        state.param.watch(self._on_result, "result")
        state.param.watch(self._on_measured, "measured")
        self.param.watch(self._on_feature, "feature")
        self.param.watch(lambda e: setattr(self._count, "object", self._count_text()), "signal")
        self._layout = pn.Column(
            pn.pane.Markdown(_RANKING_HELP, sizing_mode="stretch_width", styles={"font-size": "0.9em"}),
            # a FlexBox: on a narrow screen the count wraps under the buttons instead of over them
            pn.FlexBox(pn.pane.Markdown("**Signal type:**", margin=(0, 5, 0, 10), align="center", width=100), self._filter,
                       self._count, flex_wrap="wrap", align_items="center", sizing_mode="stretch_width",
                       css_classes=["gv-ranking-controls"]),
            self.table,
            # a FlexBox: beside a narrow sidebar the definition wraps under the trend instead of cutting it off
            pn.FlexBox(self.trend, pn.Column(self.definition, width=380, margin=(10, 10)), flex_wrap="wrap",
                       sizing_mode="stretch_width"),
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

    def _on_measured(self, event: param.parameterized.Event) -> None:
        self.revision += 1  # redraws the trend with (or without) the record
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
        # Eq. 20 maps the first condition to 0 and the last to 1 whatever the sign: say when the feature falls
        falls = sc is not None and sc.pcc_mean is not None and sc.pcc_mean < 0
        return (f"{feat} ({indicator_of(feat).name}): normalised trend, {pcc}"
                + (" (the feature falls as the damage grows; Eq. 20 maps it onto 0 → 1)" if falls else ""))

    def _trend_dmap(self) -> hv.DynamicMap:
        # One DynamicMap updated in place (new data, title and ranges) instead of a new Bokeh figure per
        # selection, several times faster (docs/benchmarks.md#figures-behind-code-comments). The layers are the
        # same for every frame.
        stream = hv.streams.Params(self, ["feature", "revision"])
        return hv.DynamicMap(lambda feature, revision: self._trend_overlay(), streams=[stream]).opts(
            hv.opts.Overlay(legend_position="top_left", responsive=True, height=320, show_grid=True,
                            fontsize={"title": "10.5pt"}, framewise=True, hooks=[_measured_entry]),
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
        return hv.Overlay([ref, per, err, line, pts, *self._measured_layers(m, kd, vd)]).opts(title=self.trend_title())

    def _measured_layers(self, m: pd.DataFrame, kd: hv.Dimension, vd: hv.Dimension) -> list[Any]:
        """The measured record (``state.measured``) on the trend: its value of the selected feature, normalised as
        the model's (Eq. 20 by the first and last condition), as a line "measured" across the conditions; and its
        estimated damage position (median, band = spread), normalised like the dashed damage label it is read on.
        Always the same layers (empty without a record or when the feature is not comparable), so the
        DynamicMap updates in place."""
        rec, res, feat = self.state.measured, self.state.result, self.feature
        line = pd.DataFrame({"condition": [], "normalised": [], "value": []})
        band: tuple[float | None, float | None] = (None, None)
        if rec is not None and res is not None and feat and len(m):
            v = float(rec.features[FEATURE_NAMES.index(feat)])
            first, last = float(m.value.iloc[0]), float(m.value.iloc[-1])
            if comparable(feat, rec) and last != first and math.isfinite(v):
                line = pd.DataFrame({"condition": list(m.condition), "normalised": [(v - first) / (last - first)] * len(m),
                                     "value": [v] * len(m)})
            pos = estimate(rec, res)
            labels = np.asarray(res.labels, dtype=float)
            span = float(labels[-1] - labels[0])
            if pos.used and span:
                band = ((pos.low - labels[0]) / span, (pos.high - labels[0]) / span)
        unit = rec.unit if rec is not None and not scale_free(feat) else ""
        value = hv.Curve(line, kd, [vd, "value"], label=MEASURED).opts(
            color=MEASURED_COLOR, line_dash="dotdash", line_width=2.5,
            hover_tooltips=[("condition", MEASURED), ("normalised", "@normalised{0.000}"),
                            ("record's value", f"@value{{0.0000g}} {unit}".rstrip())])
        spread = hv.HSpan(*band).opts(color=MEASURED_COLOR, alpha=0.15, line_alpha=0)
        return [value, spread]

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
        res = self.state.result
        if res is not None and feat in res.negligible:
            lines += ["", f"**{ROUNDOFF_NOTE}.** The signal has zero mean by construction, so what is left is "
                          "floating-point noise ~1e-18 of the RMS; any PCC of it would be chance."]
        lines += ["", "The dashed line is the damage label normalised the same way: a perfect feature follows it."]
        lines += self._measured_text(feat)
        return "\n".join(lines)

    def _measured_text(self, feat: str) -> list[str]:
        rec, res = self.state.measured, self.state.result
        if rec is None or res is None:
            return []
        v = float(rec.features[FEATURE_NAMES.index(feat)])
        unit = "" if scale_free(feat) else f" {rec.unit}"
        what = (f"its {feat} = {v:.4g}{unit} is the green line \"{MEASURED}\" (normalised like the model's)"
                if comparable(feat, rec) else
                f"its {feat} = {v:.4g}{unit} is not drawn: {feat} has units and the record is in {rec.unit}, "
                "the model in metres; choose a scale-free feature (F12–F18, F22, F27, F29, …)")
        return ["", f"**Measured record** {md(rec.name)} (channel <code>{md(rec.channel)}</code>): {what}. "
                    + estimate(rec, res).text() + " The green band is that range, normalised like the damage label."]
