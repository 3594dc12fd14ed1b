"""The waveform view: y1 or RAW/RES/DIFF/FSB of every condition over one revolution (or the difference from the
reference condition), on the stiffness view's angle axis."""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np
import panel as pn
import param
from bokeh.models import LegendItem

from ...pipeline import StudyResult
from ..session.text import tip
from . import measured_overlay
from .curves import SIGNAL_BUTTONS, SIGNAL_LABELS, condition_color, signal_curve, signal_difference
from .figures import FigureView, angle_figure, follow_window, hover, shared_data_range
from .lesson import (
    BAND_COLUMNS,
    PINNED_ALPHA,
    PINNED_DASH,
    Emphasis,
    contact_bands,
    lesson_options,
    pinned_pairs,
    put_bands,
)
from .stiffness_view import difference_toggle, fit_to_width, legend

__all__ = ["WaveformView", "SIGNAL_BUTTONS"]



class WaveformView(FigureView):
    """y1 or RAW/RES/DIFF/FSB per condition over one revolution, on the stiffness view's angle axis.

    Overlaid in one figure (legend: click a condition to hide it), or one small plot per condition; either
    way on one common y range that follows the visible angle window (so growth with damage reads directly) and
    linked in x with the stiffness view. Switching the signal type rewrites data and labels in place. With
    *difference* on, each condition minus the reference (the first condition) [nm]. The pitted teeth of the
    emphasised condition are banded; a pinned baseline is drawn dashed.
    """

    _watch = ("result", "signal", "baseline", "measured")

    arrangement = param.Selector(default="overlaid", objects=["overlaid", "one per condition"],
                                 doc="All conditions in one figure, or a figure per condition")

    def __init__(self, state: Any, **params: Any) -> None:
        super().__init__(state, **params)
        self._figs: list[Any] = []
        self._hovers: dict[str, Any] = {}
        self._emph = Emphasis()
        self._opts = lesson_options(state)
        self._opts.param.watch(self._on_change, ["difference"])
        self.param.watch(self._on_change, ["arrangement"])
        self._toggle = difference_toggle(state)
        self._controls = [pn.FlexBox(   # wraps on a narrow screen (a Row's minimum width is its widgets' sum)
            pn.widgets.RadioButtonGroup.from_param(
                state.param.signal, label="signal", options={v: k for k, v in SIGNAL_BUTTONS.items()},
                color="primary", variant="outline", width=360),
            pn.widgets.RadioButtonGroup.from_param(self.param.arrangement, color="default",
                                                   variant="outline", width=280, css_classes=["gv-wave-arrangement"]),
            self._toggle, flex_wrap="wrap", sizing_mode="stretch_width")]

    def _structure(self, res: StudyResult) -> Hashable:
        pairs = tuple(n for _, _, n in pinned_pairs(res, self.state.baseline)[0])
        return (tuple(c.name for c in res.scenario.conditions), res.stiffness[0].geo.pinion.Z, self.arrangement,
                self._opts.difference, pairs)

    def _build(self, res: StudyResult) -> list[Any]:
        z = res.stiffness[0].geo.pinion.Z
        conds = res.scenario.conditions
        overlaid = self.arrangement == "overlaid"
        diff = self._opts.difference
        key = "dwave" if diff else "wave"
        y_range = shared_data_range(self.state, key)
        shown = list(range(1, len(conds)) if diff else range(len(conds)))
        pinned = {i: j for i, j, _ in pinned_pairs(res, self.state.baseline)[0] if not diff or (i and j)}
        self._figs, self._hovers = [], {}
        self._emph.clear()
        band_src = self.source(f"{key}contact", BAND_COLUMNS)
        items: dict[int, list[LegendItem]] = {}
        lines, bands = [], None
        fig = None
        # overlaid: drawn from the last condition to the first, so the healthy trace is never hidden
        for i in (reversed(shown) if overlaid else shown):
            cond = conds[i]
            last = i == shown[-1]   # one x label under the stack of small multiples
            if fig is None or not overlaid:
                fig = angle_figure(self.state, cond.name, self._height(overlaid, last), None,
                                   x_label=overlaid or last, z=z, y_range=y_range)
                if overlaid:    # the same frame whatever the legend's rows (the band labels sit at its top)
                    fig.frame_height = self._height(True, False) - 90
                else:
                    fig.yaxis.ticker.desired_num_ticks = 4
                bands = contact_bands(fig, band_src)
                self._figs.append(fig)
            r = fig.line("angle", "w", source=self.source(f"{key}:{cond.name}", ("angle", "w", "tooth")),
                         color=condition_color(i), line_width=1.5, name=f"{key}:{cond.name}")
            tool = hover([r], [], mode="vline" if not overlaid else "mouse")
            fig.add_tools(tool)
            self._hovers[cond.name] = tool
            items[i] = [LegendItem(label=cond.name, renderers=[self._emph.add(cond.name, r)])]
            lines.append(r)
            if i in pinned:
                p = fig.line("angle", "w", source=self.source(f"pin:{key}:{cond.name}", ("angle", "w")),
                             color=condition_color(i), line_width=1.5, line_dash=PINNED_DASH, name=f"pin:{key}:{cond.name}")
                p.glyph.line_alpha = PINNED_ALPHA
                fig.add_tools(hover([p], [("pinned", cond.name), ("pinion angle", "@angle{0.00} deg"),
                                          ("value", "@w{0.0000} nm")]))
                items[i].append(LegendItem(label=f"pinned: {cond.name}", renderers=[self._emph.add(cond.name, p, PINNED_ALPHA)]))
                lines.append(p)
        y_range.renderers = lines
        follow_window(self.state, "waveform", self._figs)
        if overlaid:
            band_item = [LegendItem(label="pitted tooth in contact", renderers=[bands])]
            legend(self._figs[0], [it for i in shown for it in items[i][:1]] + band_item
                   + [it for i in shown for it in items[i][1:]])
            fit_to_width(self._figs[:1])
        measured_overlay.add_to_waveform(self, self._figs[0])   # the measured record, on its own y axis
        return list(self._figs)

    @staticmethod
    def _height(overlaid: bool, last: bool) -> int:
        return 320 if overlaid else (200 if last else 170)

    def _source(self, res: StudyResult, i: int) -> Any:
        return res.records[i] if self.state.signal == "y1" else res.signals[0][i]

    def _refresh(self, res: StudyResult) -> None:
        sig = self.state.signal
        conds = res.scenario.conditions
        z = res.stiffness[0].geo.pinion.Z
        diff = self._opts.difference
        label = SIGNAL_LABELS[sig]
        what = label + (" (static deflection removed)" if sig == "y1" else "")
        ref = conds[0].name
        toggle = f"difference from '{ref}'"
        if self._toggle.label != toggle:
            self._toggle.label = toggle
        for i, cond in enumerate(conds):
            if diff and i == 0:
                continue
            if diff:
                def columns(i: int = i) -> dict[str, Any]:
                    deg, y = signal_difference(res, i, sig)
                    return {"angle": deg, "w": y, "tooth": np.minimum((deg // (360.0 / z)).astype(int), z - 1) + 1}
                self.put(f"dwave:{cond.name}", (self._source(res, i), self._source(res, 0), sig), columns)
                tips = [("condition", tip(cond.name)), ("pinion angle", "@angle{0.00} deg"),
                        (f"Δ {label} vs '{tip(ref)}'", "@w{0.0000} nm"), ("tooth entered last", "@tooth")]
            else:
                def columns(i: int = i) -> dict[str, Any]:
                    deg, y = signal_curve(res, i, sig)
                    return {"angle": deg, "w": y, "tooth": np.minimum((deg // (360.0 / z)).astype(int), z - 1) + 1}
                self.put(f"wave:{cond.name}", (self._source(res, i), sig), columns)
                tips = [("condition", tip(cond.name)), ("pinion angle", "@angle{0.00} deg"), (f"{label}", "@w{0.0000} nm"),
                        ("tooth entered last", "@tooth")]
            if self._hovers[cond.name].tooltips != tips:
                self._hovers[cond.name].tooltips = tips
        base = self.state.baseline
        for i, j, n in pinned_pairs(res, base)[0]:
            owner = base.records[j] if sig == "y1" else base.signals[0][j]
            if diff and i and j:
                owner0 = base.records[0] if sig == "y1" else base.signals[0][0]
                self.put(f"pin:dwave:{n}", (owner, owner0, sig),
                         lambda j=j: dict(zip(("angle", "w"), signal_difference(base, j, sig), strict=True)))
            elif not diff:
                self.put(f"pin:wave:{n}", (owner, sig), lambda j=j: dict(zip(("angle", "w"), signal_curve(base, j, sig),
                                                                              strict=True)))
        if diff:
            titles = ([f"Δ {what}: each condition minus '{ref}', over one pinion revolution"]
                      if len(self._figs) == 1 else [f"{c.name} − {ref}: Δ {what}" for c in conds[1:]])
            y_label = f"Δ {label} (nm)"
        else:
            titles = ([f"Vibration {what} of every condition over one revolution"] if len(self._figs) == 1
                      else [f"{c.name}: {what}" for c in conds])
            y_label = f"{label} (nm)"
        for fig, title in zip(self._figs, titles, strict=True):
            if fig.title.text != title:
                fig.title.text = title
            if fig.yaxis[0].axis_label != y_label:
                fig.yaxis[0].axis_label = y_label
        measured_overlay.refresh_waveform(self, res)

    def _emphasise(self, res: StudyResult) -> None:
        focus = self.state.focus
        self._emph.apply(focus)
        key = "dwavecontact" if self._opts.difference else "wavecontact"
        height = self._height(len(self._figs) == 1, False) - (90 if len(self._figs) == 1 else 40)
        put_bands(self, key, res, focus, height)
