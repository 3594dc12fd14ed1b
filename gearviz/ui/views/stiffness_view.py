"""The mesh stiffness view: k_t of every condition over one revolution (or ΔK against the reference), and the Eq. 10
table below it."""

from __future__ import annotations

import math
from collections.abc import Hashable
from typing import Any

import numpy as np
import panel as pn
from bokeh.models import BasicTicker, ColorBar, CustomJS, FactorRange, LabelSet, Legend, LegendItem, LinearColorMapper
from bokeh.palettes import Reds256

from ...pipeline import StudyResult
from .curves import condition_color, reduction, stiffness_curve, stiffness_difference, teeth_text
from .figures import FigureView, angle_figure, follow_window, hover, plain_figure, shared_data_range
from .lesson import (
    BAND_COLUMNS,
    PINNED_ALPHA,
    PINNED_DASH,
    Emphasis,
    compare_controls,
    contact_bands,
    lesson_options,
    pinned_pairs,
    put_bands,
)

__all__ = ["StiffnessView", "KT_LABEL", "DKT_LABEL", "PERIOD_LABEL", "legend", "fit_to_width"]

KT_LABEL = "mesh stiffness k_t (GN/m)"
DKT_LABEL = "ΔK = k_t − k_t,ref (MN/m)"
PERIOD_LABEL = "mesh period p (starts when tooth p enters mesh)"
KT_HEIGHT = 330
KT_FRAME = KT_HEIGHT - 90
"""Height of the k_t frame [px]: the figure grows by its legend's rows."""


def legend(fig: Any, items: list[LegendItem]) -> Legend:
    """A legend between title and frame (never over the data); click an entry to hide it. On as many rows (up to 3)
    as its labels need at the figure's width (:func:`fit_to_width`: a row wider than the figure is cut at both ends)."""
    leg = Legend(items=items, orientation="horizontal", click_policy="hide", label_text_font_size="11px", margin=0,
                 padding=2, spacing=12, border_line_alpha=0, glyph_height=14, label_height=14, nrows="auto")
    fig.add_layout(leg, "above")
    return leg


# On every new width of a figure: its legends on the rows their labels need (≈ 6.5 px a character, 36 px a swatch
# and spacing), and, for the Eq. 10 table, its labels' size from the width of a cell (hidden when too narrow to hold
# "0.0": the colour and the hover still say it).
_FIT_JS = """const fig = cb_obj; const w = fig.inner_width; if (!w) return;
for (const a of fig.above) { if (a.items === undefined || a.nrows === undefined) continue;
  const text = (it) => String(it.label && it.label.value !== undefined ? it.label.value : (it.label || ''));
  const need = a.items.reduce((sum, it) => sum + 36 + 6.5 * text(it).length, 0);
  const rows = Math.min(3, Math.max(1, Math.ceil(need / w))); const want = rows > 1 ? rows : 'auto';
  if (a.nrows !== want) a.nrows = want; }
if (labels !== null && fig === table) { const cell = w / z; const px = Math.min(10.5, (cell - 3) / 1.5);
  labels.visible = px >= 6.5; if (px >= 6.5) labels.text_font_size = px.toFixed(1) + 'px'; }"""


def fit_to_width(figs: list[Any], table: Any = None, labels: Any = None, z: int = 0) -> None:
    """Refit ``figs``' legends (and the Eq. 10 ``table``'s cell ``labels``, ``z`` columns) whenever their width
    changes: one callback for them all."""
    cb = CustomJS(args={"table": table, "labels": labels, "z": z}, code=_FIT_JS)
    for f in figs:
        f.js_on_change("inner_width", cb)


def _cell_text(v: float) -> str:
    """An Eq. 10 cell's label: one decimal under 10 %, whole percent above (never more than three characters, so a
    cell of a narrow table holds it); none under 0.05 %."""
    return "" if v < 0.05 else f"{v:.1f}" if v < 9.95 else f"{v:.0f}"


def difference_toggle(state: Any) -> pn.widgets.Toggle:
    """The "difference from the reference" toggle (every copy is linked to the session's one option)."""
    return pn.widgets.Toggle.from_param(lesson_options(state).param.difference, label="difference from reference",
                                        width=230, css_classes=["gv-difference"])


class StiffnessView(FigureView):
    """k_t over one revolution for every condition with the single/double-pair zones, and the Eq. 10 table.

    With *difference* on, the upper figure shows ΔK of every condition against the reference (the first one),
    in MN/m. The y axis follows the visible angle window; the pitted teeth of the emphasised condition are
    banded; a pinned baseline is drawn dashed.
    """

    _watch = ("result", "baseline")

    def __init__(self, state: Any, **params: Any) -> None:
        super().__init__(state, **params)
        self._opts = lesson_options(state)
        self._opts.param.watch(self._on_change, ["difference"])
        self._emph = Emphasis()
        self._toggle = difference_toggle(state)
        self._controls = [pn.Row(self._toggle, compare_controls(state), sizing_mode="stretch_width",
                                 css_classes=["gv-stiffness-controls"])]

    def _structure(self, res: StudyResult) -> Hashable:
        pairs = tuple(n for _, _, n in pinned_pairs(res, self.state.baseline)[0])
        return (tuple(c.name for c in res.scenario.conditions), res.stiffness[0].geo, self._opts.difference, pairs)

    def _build(self, res: StudyResult) -> list[Any]:
        geo = res.stiffness[0].geo
        z = geo.pinion.Z
        names = [c.name for c in res.scenario.conditions]
        diff = self._opts.difference
        self._emph.clear()
        key = "dkt" if diff else "kt"
        y_range = shared_data_range(self.state, key)
        title = (f"ΔK: each condition's mesh stiffness minus '{names[0]}'" if diff
                 else "Mesh stiffness k_t over one pinion revolution")
        fig = angle_figure(self.state, title, KT_HEIGHT, DKT_LABEL if diff else KT_LABEL, z=z, y_range=y_range)
        fig.frame_height = KT_FRAME   # the same frame whatever the legend's rows (the band labels sit at its top)
        d, dbl = math.degrees(geo.mesh_angle), math.degrees(geo.double_pair_angle)
        x0 = np.arange(z) * d
        zones = fig.vstrip("x0", "x1", source=self.fixed(x0=x0, x1=x0 + dbl), fill_color="#9ecae1", fill_alpha=0.3,
                           line_alpha=0, level="underlay")
        bands = contact_bands(fig, self.source("contact", BAND_COLUMNS))
        value = ("ΔK", "@k_t{0.000} MN/m") if diff else ("k_t", "@k_t{0.0000} GN/m")
        items, pins, lines = [], [], []
        for i, n in enumerate(names):
            if diff and i == 0:
                continue
            r = fig.line("angle", "k_t", source=self.source(f"{key}:{n}", ("angle", "k_t", "teeth")),
                         color=condition_color(i), line_width=2, name=f"{key}:{n}")
            fig.add_tools(hover([r], [("condition", n), ("pinion angle", "@angle{0.00} deg"), value,
                                      ("teeth in mesh", "@teeth")]))
            items.append(LegendItem(label=n, renderers=[self._emph.add(n, r)]))
            lines.append(r)
        for i, j, n in pinned_pairs(res, self.state.baseline)[0]:
            if diff and (i == 0 or j == 0):
                continue
            r = fig.line("angle", "k_t", source=self.source(f"pin:{key}:{n}", ("angle", "k_t")), color=condition_color(i),
                         line_width=1.5, line_dash=PINNED_DASH, name=f"pin:{key}:{n}")
            pins.append(LegendItem(label=f"pinned: {n}", renderers=[self._emph.add(n, r, PINNED_ALPHA)]))
            r.glyph.line_alpha = PINNED_ALPHA
            lines.append(r)
        y_range.renderers = lines
        follow_window(self.state, "stiffness", [fig])
        legend(fig, [*items, LegendItem(label="shaded: two pairs in contact", renderers=[zones]), *pins,
                     LegendItem(label="pitted tooth in contact", renderers=[bands])])
        self._fig = fig

        rows = [f"{n} · {part}" for n in names[1:] for part in ("single", "double")]
        self._cmap = LinearColorMapper(palette=Reds256[::-1], low=0.0, high=1.0)
        table = plain_figure(f"Stiffness reduction per mesh period vs '{names[0]}' (Eq. 10, paper's Table 2)",
                             90 + 24 * len(rows), PERIOD_LABEL, "condition · contact part", tools="save",
                             x_range=(0.5, z + 0.5), y_range=FactorRange(*reversed(rows)))
        src = self.source("eq10", ("period", "row", "zvalues", "text", "ink"))
        cells = table.rect("period", "row", 1, 1, source=src, fill_color={"field": "zvalues", "transform": self._cmap},
                           line_color="white", name="eq10")
        labels = LabelSet(x="period", y="row", text="text", text_color="ink", source=src, text_align="center",
                          text_baseline="middle", text_font_size="8pt")
        table.add_layout(labels)
        fit_to_width([fig, table], table, labels, z)
        table.add_tools(hover([cells], [("mesh period", "@period"), ("condition · part", "@row"),
                                        ("Eq. 10 reduction δ", "@zvalues{0.00} %")]))
        table.add_layout(ColorBar(color_mapper=self._cmap, title="δ (%)", width=12, ticker=BasicTicker()), "right")
        table.xaxis.ticker = list(range(1, z + 1))
        table.center = [g for g in table.center if g not in table.grid]   # no grid lines (no models for them)
        return [fig, table]

    def _refresh(self, res: StudyResult) -> None:
        conds = res.scenario.conditions
        label = f"difference from '{conds[0].name}'"
        if self._toggle.label != label:
            self._toggle.label = label
        if self._opts.difference:
            ref = res.stiffness[0]
            for c, ks in list(zip(conds, res.stiffness, strict=True))[1:]:
                def delta(ks: Any = ks) -> dict[str, Any]:
                    deg, dk = stiffness_difference(ks, ref)
                    _, _, a, b = stiffness_curve(ks)
                    return {"angle": deg, "k_t": dk, "teeth": teeth_text(a, b)}
                self.put(f"dkt:{c.name}", (ks, ref), delta)
        else:
            for c, ks in zip(conds, res.stiffness, strict=True):
                def curve(ks: Any = ks) -> dict[str, Any]:
                    deg, k, a, b = stiffness_curve(ks)
                    return {"angle": deg, "k_t": k, "teeth": teeth_text(a, b)}
                self.put(f"kt:{c.name}", (ks,), curve)
        base = self.state.baseline
        for i, j, n in pinned_pairs(res, base)[0]:
            if self._opts.difference:
                if i and j:
                    self.put(f"pin:dkt:{n}", (base.stiffness[j], base.stiffness[0]),
                             lambda j=j: dict(zip(("angle", "k_t"), stiffness_difference(base.stiffness[j],
                                                                                         base.stiffness[0]), strict=True)))
            else:
                self.put(f"pin:kt:{n}", (base.stiffness[j],),
                         lambda j=j: dict(zip(("angle", "k_t"), stiffness_curve(base.stiffness[j])[:2], strict=True)))
        self.put("eq10", tuple(res.stiffness), lambda: self._cells(res))

    def _emphasise(self, res: StudyResult) -> None:
        focus = self.state.focus
        self._emph.apply(focus)
        put_bands(self, "contact", res, focus, KT_FRAME)

    def _cells(self, res: StudyResult) -> dict[str, list]:
        """Eq. 10 cells: period, row, δ [%], its label and the label's ink (white on dark cells)."""
        ref = res.stiffness[0]
        rows, cols, vals = [], [], []
        for cond, ks in list(zip(res.scenario.conditions, res.stiffness, strict=True))[1:]:
            t = reduction(ks, ref)
            for part, v in (("single", t.single), ("double", t.double)):
                rows += [f"{cond.name} · {part}"] * len(v)
                cols += list(range(1, len(v) + 1))
                vals += [float(x) for x in v]
        top = max(1.0, max(vals, default=1.0))
        self._cmap.update(low=0.0, high=top)
        return {"period": cols, "row": rows, "zvalues": vals, "text": [_cell_text(v) for v in vals],
                "ink": ["white" if v > 0.55 * top else "black" for v in vals]}
